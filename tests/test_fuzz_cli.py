"""Fuzz of the command line: argv mutations of valid commands.

main(argv) must return an int exit status and never raise; a bad-input exit (2) prints
exactly one stderr line, ``hpf-pin: error: ...``, and nothing says "Traceback" or
"internal error". Each base command keeps its command word and a fixed head (and, for
``view``, its ``--html`` tail, so that no mutation starts a viewer that waits); the
tokens between are mutated from a pool of bad and good values. Derandomized: CI sees
the same :data:`CLI_EXAMPLES` examples every time.
"""

from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hpf_pin.cli import main

from .conftest import CONFIGS, TWO_LINK

CLI_EXAMPLES = 80


@pytest.fixture(scope="module")
def place(tmp_path_factory):
    """A short scenario, a short comparison, a saved run, a file and a folder to point at."""
    from hpf_pin.config import _read_yaml

    root = tmp_path_factory.mktemp("cli_fuzz")
    d = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
    d["robot"]["urdf"] = str(TWO_LINK)
    d["simulation"].update(duration=0.05, settle_time=0.0)
    (root / "c.yaml").write_text(yaml.safe_dump(d))
    cmp = copy.deepcopy(_read_yaml(CONFIGS / "paper_case1.yaml", None)[1])
    cmp["robot"]["urdf"] = str(TWO_LINK)
    cmp["simulation"].update(duration=0.05, settle_time=0.0)
    cmp["runs"] = cmp["runs"][:2]
    (root / "cmp.yaml").write_text(yaml.safe_dump(cmp))
    assert main(["run", str(root / "c.yaml"), "--no-progress", "--no-figure", "--no-check",
                 "--out", str(root / "saved")]) == 0
    (root / "file.txt").write_text("not a folder\n")
    (root / "dir").mkdir()
    return root


def _bases(p) -> list[tuple[list[str], list[str], list[str]]]:
    """(head, middle, tail) of each valid command; only the middle is mutated."""
    out, cfg = str(p / "out"), str(p / "c.yaml")
    return [
        (["run", cfg], ["--no-progress", "--no-figure", "--no-check", "--out", out], []),
        (["inspect"], [cfg, "--json"], []),
        (["compare", str(p / "cmp.yaml")], ["--workers", "1", "--out", str(p / "cmp_out")], []),
        (["view", str(p / "saved")], ["--fps", "30"], ["--html", str(p / "page.html")]),
        (["init", str(TWO_LINK)], ["--out", str(p / "init.yaml"), "--overwrite"], []),
        (["sweep", cfg], ["--set", "controller.K_fp=50,60", "--workers", "1", "--no-progress", "--out",
                          str(p / "sweep_out")], []),
        (["tune", cfg], ["--trials", "2", "--workers", "1", "--no-progress", "--out", str(p / "tune_out")], []),
    ]


def _pool(p) -> list[str]:
    return ["--out", "--duration", "--workers", "--html", "--fps", "--ee", "--target-force", "--json", "--csv",
            "--no-figure", "--no-check", "--no-progress", "--overwrite", "--bogus", "-", "--", "0", "-1", "1",
            "0.02", "1e9", "1e-9", "nan", "inf", "-inf", "x", "", " ", "\x00", "/proc/hpf/x", "../../x",
            str(p / "file.txt"), str(p / "dir"), str(p / "file.txt" / "sub"), str(p / "c.yaml"), str(p / "cmp.yaml"),
            str(p / "saved"), str(p / "missing.yaml"), str(TWO_LINK), "ee", "tool0", "run", "inspect", "compare",
            "init", "1" * 400, "é", "--duration=0", "--workers=-1", "--fps=0",
            "--set", "--sample", "--samples", "--seed", "--resume", "--keep-logs", "--scheduler", "--trials",
            "--param", "--tune", "tcp://127.0.0.1:1", "controller.K_fp=", "controller.K_fp=uniform(1,2)",
            "controller.K_fp=uniform(2,1)", "x=gauss(1,2)", "plant.viscous.9=1", "controller.K_d.0.1=5",
            "nominal.links.link1.mass=choice(-1,8)", "runs=1", "sweep", "tune"]


@st.composite
def argv(draw, bases, pool):
    head, middle, tail = draw(st.sampled_from(bases))
    middle = list(middle)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "replace", "insert", "insert"]))
        i = draw(st.integers(0, len(middle)))
        if op == "delete" and i < len(middle):
            del middle[i]
        elif op == "replace" and i < len(middle):
            middle[i] = draw(st.sampled_from(pool))
        else:
            middle.insert(i, draw(st.sampled_from(pool)))
    return head + middle + tail


def test_cli_mutations_exit_with_a_status_and_one_line(place, capsys, monkeypatch):
    monkeypatch.chdir(place)  # relative outputs (runs/, --out -1, init's default) land here
    bases, pool = _bases(place), _pool(place)
    seen = []

    @settings(max_examples=CLI_EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(argv(bases, pool))
    def check(args):
        capsys.readouterr()
        rc = main(args)
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert isinstance(rc, int) and rc in (0, 1, 2), (args, rc, err)
        assert "Traceback" not in out + err and "internal error" not in err, (args, err)
        if rc == 2:
            assert len(lines) == 1 and lines[0].startswith("hpf-pin: error: "), (args, err)
        if rc == 1:
            assert lines and lines[-1].startswith("hpf-pin: error: "), (args, err)
        seen.append(rc)

    check()
    assert len(seen) >= CLI_EXAMPLES // 2 and 2 in seen  # it ran, and met bad input
