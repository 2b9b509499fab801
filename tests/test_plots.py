"""The figure of a run and of a comparison read at a glance: units, desired curves, joint names, runs apart."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from hpf_pin import plots
from hpf_pin.cli import _print_metrics, main
from hpf_pin.compare import _error_window
from hpf_pin.config import load_config
from hpf_pin.metrics import compute_metrics
from hpf_pin.plots import build_figure, joint_labels
from hpf_pin.runfolder import write_run
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS

UNIT = re.compile(r"\[(m|mm|N|rad|rad/s|s)\]$")


@pytest.fixture(scope="module")
def two_link_run():
    cfg = load_config(CONFIGS / "paper_two_link.yaml", {"simulation.duration": 0.2})
    return cfg, build_scenario(cfg).run()


@pytest.fixture(scope="module")
def panda_run():
    """A 7-joint arm whose config sets robot.joints (the fingers locked)."""
    cfg = load_config(CONFIGS / "panda_wall.yaml", {"simulation.duration": 0.05})
    assert cfg.robot.joints
    return cfg, build_scenario(cfg).run()


def _fig(result, runs=None, **kw):
    runs = runs or [("NNO + HPFTC", result.arrays)]
    return build_figure(runs, result.K_minus, ["x", "y"], "test", **kw)


def _actual(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("desired")]


def _desired(ax):
    return [ln for ln in ax.get_lines() if ln.get_label().startswith("desired")]


def _dashes(line):
    """The line's (offset, on-off sequence) in points, before scaling by its width."""
    return getattr(line, "_unscaled_dash_pattern", getattr(line, "_dash_pattern", None))


def _legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


def test_every_panel_has_time_and_a_unit_on_its_axes(two_link_run):
    _, result = two_link_run
    fig = _fig(result, joint_names=result.joint_names)
    axes = fig.axes
    assert len(axes) == 8
    for ax, letter in zip(axes, "abcdefgh"):
        assert ax.get_title().startswith(f"({letter})")
        assert ax.get_xlabel() == "t [s]"
        assert UNIT.search(ax.get_ylabel()), ax.get_ylabel()
    assert axes[2].get_ylabel().endswith("[mm]") and "[mm]" in axes[2].get_title()


def test_desired_curves_are_on_top_and_apart():
    """A scenario with two position axes: desired x and desired y differ in colour and dashes, above the actual."""
    t = np.linspace(0.0, 1.0, 50)
    n = len(t)
    X_d = np.stack([0.1 * t, 0.2 * t], axis=1)
    arrays = {"t": t, "X": X_d + 1e-4, "X_d": X_d, "F": np.ones((n, 1)), "F_d": np.ones((n, 1)),
              "q": np.zeros((n, 2)), "q_hat": np.zeros((n, 2)), "v": np.zeros((n, 2)), "v_hat": np.zeros((n, 2))}
    for runs in ([("a", arrays)], [("a", arrays), ("b", arrays)]):
        fig = build_figure(runs, np.diag([1.0, 1.0]), ["x", "y"])
        ax = fig.axes[0]
        des = _desired(ax)
        assert [d.get_label() for d in des] == ["desired x", "desired y"]
        assert {"desired x", "desired y"} <= set(_legend_texts(ax))
        assert min(d.get_zorder() for d in des) > max(a.get_zorder() for a in _actual(ax))
        dx, dy = des
        assert to_rgba(dx.get_color()) != to_rgba(dy.get_color())
        assert _dashes(dx) != _dashes(dy)
        for d in des:
            assert d.get_linestyle() != "-"
            assert all(to_rgba(d.get_color()) != to_rgba(a.get_color()) for a in _actual(ax))


def test_position_error_is_in_mm(two_link_run):
    _, result = two_link_run
    fig = _fig(result)
    a = result.arrays
    i = int(np.flatnonzero(np.diag(result.K_minus) > 1e-6)[0])
    line = _actual(fig.axes[2])[0]
    np.testing.assert_allclose(line.get_ydata(), 1000.0 * (a["X"][:, i] - a["X_d"][:, i]))
    np.testing.assert_allclose(_actual(fig.axes[0])[0].get_ydata(), a["X"][:, i])  # tracking stays in m


def test_joint_names_in_titles_and_legends(panda_run):
    cfg, result = panda_run
    names = result.joint_names
    assert names == cfg.robot.joints
    fig = build_figure([("NNO + HPFTC", result.arrays)], result.K_minus, cfg.robot.task_axes, joint_names=names)
    shown = set()
    for ax in fig.axes[4:]:
        shown |= set(_legend_texts(ax))
        assert not re.search(r"joint \d", ax.get_title())
    assert set(names) <= shown
    assert names[0] in fig.axes[4].get_title() and names[-1] in fig.axes[5].get_title()
    assert max(len(ax.get_title()) for ax in fig.axes) < 72  # long names do not run off the panel


def test_joint_fallback_only_without_names():
    assert joint_labels(3) == ["joint 1", "joint 2", "joint 3"]
    assert joint_labels(2, ["a", "b", "c"]) == ["joint 1", "joint 2"]  # names of another arm
    assert joint_labels(2, ["shoulder", "elbow"]) == ["shoulder", "elbow"]


def test_run_folder_figure_gets_the_joint_names(panda_run, tmp_path, monkeypatch):
    cfg, result = panda_run
    seen = {}
    real = plots.build_figure

    def spy(*args, **kw):
        seen.update(kw)
        return real(*args, **kw)

    monkeypatch.setattr(plots, "build_figure", spy)
    write_run(tmp_path / "run", result, cfg)
    assert seen["joint_names"] == cfg.robot.joints
    assert (tmp_path / "run" / "figure.png").read_bytes()[:4] == b"\x89PNG"


def test_compare_runs_stay_apart(tmp_path, monkeypatch):
    seen = {}
    real = plots.plot_runs

    def spy(runs, *args, **kw):
        seen["runs"], seen["kw"] = runs, kw
        fig = build_figure(runs, args[0], args[2] if len(args) > 2 else None, **kw)
        seen["fig"] = fig
        return real(runs, *args, **kw)

    monkeypatch.setattr(plots, "plot_runs", spy)
    out = tmp_path / "cmp"
    assert main(["compare", str(CONFIGS / "paper_case1.yaml"), "--duration", "0.1", "--workers", "1",
                 "--out", str(out)]) == 0
    assert seen["kw"]["joint_names"] == ["joint1", "joint2"]
    fig = seen["fig"]
    labels = [r[0] for r in seen["runs"]]
    assert len(labels) == 3
    for ax in fig.axes:
        lines = _actual(ax)
        assert len(lines) == 3
        colours = [to_rgba(ln.get_color()) for ln in lines]
        assert len(set(colours)) == 3
        widths = [ln.get_linewidth() for ln in lines]
        assert widths == sorted(widths, reverse=True) and widths[0] > widths[-1]  # the first runs show around
        assert all(ln.get_alpha() is not None and ln.get_alpha() < 1 for ln in lines)
    for p in range(1, 8):  # one colour per run in every panel
        assert [ln.get_color() for ln in _actual(fig.axes[p])] == [ln.get_color() for ln in _actual(fig.axes[0])]
    run_legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert run_legend == labels


def _header(metrics) -> str:
    buf = io.StringIO()
    _print_metrics(metrics, buf)
    return buf.getvalue().splitlines()[0]


def test_metrics_header_names_the_window(two_link_run):
    _, result = two_link_run
    m = compute_metrics(result)
    assert "t >= 2 s" in _header(m) and "settle" not in _header(m)
    m_contact = dict(m, settle_from="contact", window_start=2.001, contact_time=0.001)
    assert "t >= contact + 2 s" in _header(m_contact)
    buf = io.StringIO()
    _print_metrics(m_contact, buf)
    assert "window from t = 2.001 s" in buf.getvalue()


def test_metrics_of_a_contact_window_say_so():
    cfg = load_config(CONFIGS / "ur5_table.yaml", {"simulation.duration": 0.05})
    assert cfg.simulation.settle_from == "contact"
    m = compute_metrics(build_scenario(cfg).run())
    assert m["settle_from"] == "contact"
    assert "t >= contact + 2 s" in _header(m)


def test_comparison_text_names_the_window():
    base = {"settle_time": 2.0, "name": "a"}
    assert _error_window([dict(base, settle_from="start", window_start=2.0)], 2.0) == "t >= 2 s"
    both = [dict(base, settle_from="contact", window_start=3.2), dict(base, name="b", settle_from="contact",
                                                                      window_start=3.2)]
    assert _error_window(both, 2.0) == "t >= contact + 2 s, t >= 3.200 s"
    apart = [both[0], dict(both[1], window_start=None)]
    text = _error_window(apart, 2.0)
    assert "a: t >= contact + 2 s, t >= 3.200 s" in text and "b: t >= contact + 2 s, no contact" in text
