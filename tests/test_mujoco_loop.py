"""The loop around the MuJoCo plant: measured through the sensor layer, and drawn by the viewer, as around the
native plant.

A sensor profile's encoders, force estimate and drive act on the MuJoCo plant's q and F_e as on the native
plant's (the same noise streams, so the two runs agree to the plants' own difference); ``hpf-pin view --html``
of a MuJoCo run draws the same scene as of a native run: the arm, the surface, the force arrow whose length
follows the logged F_e (the browser test screenshots it).
"""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.cli import main
from hpf_pin.config import load_config, parse_config
from hpf_pin.init import scenario_for
from hpf_pin.init_engine import apply
from hpf_pin.metrics import compute_metrics
from hpf_pin.runfolder import write_run
from hpf_pin.scenario import build_scenario

from ._screenshot import read_png
from .test_viz import (  # noqa: F401
    PAPER,
    SIZE,
    _animated_lengths,
    animation_of,
    chromium,
    head_length,
    row_variation,
    scene_commands,
    scene_objects,
    scene_region,
    screenshot,
    warm_pixels,
)

pytest.importorskip("mujoco")

from hpf_pin.plants.mujoco_plant import MujocoPlant  # noqa: E402


def test_a_sensed_run_on_the_mujoco_plant_matches_the_native_one():
    """init's Panda scenario measured and driven as the franka profile says (torque-sensor force estimate,
    low-pass, rate limit, the arm's own gravity compensation), 2 s on either plant."""
    native = scenario_for("panda", sensors="franka").data
    native["simulation"].update(duration=2.0, settle_time=0.5)  # metrics over t >= contact + 0.5 s
    results = {}
    for engine, data in (("native", native), ("mujoco", apply(native, "mujoco"))):
        sim = build_scenario(parse_config(data, ".", source=engine))
        assert isinstance(sim.plant, MujocoPlant) == (engine == "mujoco") and sim.sensors is not None
        results[engine] = sim.run()
    a, b = results["native"].arrays, results["mujoco"].arrays
    F_d = float(np.max(np.abs(a["F_d"])))
    assert np.min(np.linalg.norm(b["F_e"][-500:], axis=1)) > 0.5 * F_d  # in contact over the last 0.5 s
    assert np.sqrt(np.mean(np.sum((b["F_m"] - b["F_e"]) ** 2, axis=1))) > 0.05  # the estimate's noise and lag
    assert np.sqrt(np.mean(np.sum((a["F_e"] - b["F_e"]) ** 2, axis=1))) < 0.01 * F_d
    assert np.sqrt(np.mean(np.sum((a["F_m"] - b["F_m"]) ** 2, axis=1))) < 0.01 * F_d
    ma, mb = compute_metrics(results["native"]), compute_metrics(results["mujoco"])
    for key in ("rms_force_error", "rms_force_error_measured", "rms_position_error"):
        assert np.isclose(mb[key], ma[key], rtol=0.02), key


def _drawn(obj):
    """A set_object's content without its uuids (they name the objects of one page)."""
    if isinstance(obj, dict):
        return {k: _drawn(v) for k, v in obj.items() if k not in ("uuid", "geometry", "material")}
    return [_drawn(v) for v in obj] if isinstance(obj, list) else obj


def _page(tmp_path, label: str, overrides: dict):
    """The paper preset's 0.3 s run on a plant, its `hpf-pin view --html` page and its log."""
    cfg = load_config(PAPER, {"simulation.duration": 0.3, **overrides})
    out = tmp_path / label
    write_run(out, build_scenario(cfg).run(), cfg, figure=False)
    html = tmp_path / f"{label}.html"
    assert main(["view", str(out), "--html", str(html)]) == 0
    with np.load(out / "log.npz") as log:
        return html, {k: log[k] for k in ("F_e", "q")}


@pytest.mark.slow
def test_view_of_a_mujoco_run_draws_the_arm_the_surface_and_the_force_arrow(chromium, tmp_path):  # noqa: F811
    plants = (("native", {}), ("mujoco", {"plant.engine": "mujoco"}))
    pages = {label: _page(tmp_path, label, overrides) for label, overrides in plants}
    objects = {label: scene_objects(scene_commands(html.read_text())) for label, (html, _) in pages.items()}
    assert set(objects["mujoco"]) == set(objects["native"])
    assert {"surface", "force/shaft", "force/head"} <= set(objects["mujoco"])
    assert _drawn(objects["mujoco"]["surface"]) == _drawn(objects["native"]["surface"])  # the config's plane
    html, log = pages["mujoco"]
    anim = animation_of(html.read_text())
    drawn = _animated_lengths(anim, "force", head_length(objects["mujoco"]["force/head"]))
    idx = np.unique(np.r_[np.arange(0, len(log["F_e"]), 33), len(log["F_e"]) - 1])  # 30 frames/s of 1 kHz
    lengths = np.linalg.norm(log["F_e"][idx], axis=1)
    assert len(drawn) == len(idx) and drawn[-1] > 0
    assert np.allclose(drawn / drawn[-1], lengths / lengths[-1], rtol=1e-5, atol=1e-5)  # the arrow follows F_e
    shots = {label: scene_region(read_png(screenshot(str(page), tmp_path / f"{label}.png", size=SIZE)))
             for label, (page, _) in pages.items()}
    mujoco, native = shots["mujoco"], shots["native"]
    assert row_variation(mujoco) > 0.1 and warm_pixels(mujoco) > 100  # drawn: the joints and the red arrow
    assert np.mean(np.max(np.abs(mujoco - native), axis=2) > 0.1) < 0.01  # the native run's picture


@pytest.mark.slow
def test_bench_paper_times_the_mujoco_plant_beside_the_native_one(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    out = tmp_path / "bench.json"
    subprocess.run([sys.executable, str(root / "bench" / "bench_paper.py"), "--config", "ur5_table.yaml",
                    "--engines", "native", "mujoco", "--duration", "0.3", "--json", str(out)],
                   check=True, capture_output=True, text=True, timeout=300)
    records = json.loads(out.read_text())
    assert [r["config"] for r in records] == ["ur5_table (native)", "ur5_table (mujoco)"]
    for r in records:
        assert r["steps"] == 300 and 0 < r["plant_us"] < r["step_us"]
