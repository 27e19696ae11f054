"""The playground without a browser: its controls are recipe keys the session takes, a refused value
is reported and changes nothing, a saved playground run is rerun bit for bit by the recipe alone."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("meshcat")

import sliding_force as sf  # noqa: E402
from sliding_force.viz.playground import Runner, controls_for  # noqa: E402
from sliding_force.viz.playground.controls import parse_value  # noqa: E402


def runner(name: str, **overrides) -> tuple[Runner, list]:
    r = Runner(sf.Recipe.from_file(name).with_overrides(overrides), duration=2.0)
    sent: list = []
    r.publish = sent.append
    return r, sent


def do(r: Runner, **message) -> None:
    r._apply(0.0, message)  # what the runner's thread does with a queued command


@pytest.mark.parametrize(("name", "control"), [("paper", "sampled"), ("ur5_sphere_tool", "continuous")])
def test_every_live_control_is_a_key_the_session_takes(name, control):
    r, sent = runner(name, **{"sim.control": control})
    r.session.advance(0.01)
    do(r, op="push", magnitude=10.0, direction=30.0, duration=0.01)  # the tool task: 3 forces and 3 torques
    for c in controls_for(r.base):
        sensor_in_continuous = c.key.startswith("sensor.") and control == "continuous"
        if c.acts == "live" and c.key != "estimate.model" and not sensor_in_continuous:
            value = {"float": str(0.5 * (c.lo + c.hi)), "int": "1", "floats": "1.1",
                     "choice": c.choices[-1] if c.choices else None}[c.kind]  # a slider's middle
            if c.key == "estimate.delta":
                do(r, op="set", key="estimate.model", value="per_link")
            do(r, op="set", key=c.key, value=value)
    errors = [m for m in sent if m["type"] == "error"]
    assert errors == []
    keys = {e.key for e in r.session.events}
    assert {"wrench", "scenario.force.mean", "controller.alpha", "plant.viscous", "plant.friction"} <= keys
    assert control == "continuous" or "sensor.force_noise" in keys
    assert r.session.recipe.controller.gains["alpha"] == 50.0 and r.session.recipe.plant.friction == "given"


def test_a_refused_value_is_reported_and_changes_nothing():
    r, sent = runner("paper")
    do(r, op="set", key="scenario.force.mean", value="lots")
    do(r, op="set", key="sim.dt", value="0.001")
    do(r, op="rtf", value=50)
    do(r, op="rtf")
    texts = [m["text"] for m in sent if m["type"] == "error"]
    assert "scenario.force.mean takes a number [N]" in texts[0]
    assert "no control 'sim.dt'" in texts[1] and "0.1 to 10" in texts[2]
    assert texts[3] == "the rtf command needs a value: the real-time factor, from 0.1 to 10"
    assert r.session.events == [] and r.rtf == 1.0
    with pytest.raises(ValueError, match="one of sign, tanh, sat"):
        parse_value(next(c for c in r.controls.values() if c.key == "controller.switching"), "bang")
    with pytest.raises(ValueError, match="whole number"):
        parse_value(r.controls["estimate.seed"], "1.5")


def test_period_acts_from_the_next_reset():
    r, sent = runner("paper", **{"sim.control": "sampled"})
    do(r, op="set", key="sim.period", value="0.002")
    assert r.session.simulator.period == 0.001 and r.session.events == []
    do(r, op="reset")
    assert r.session.simulator.period == 0.002 and r.session.t == 0.0


def test_a_saved_playground_run_reruns_bit_for_bit(tmp_path):
    r, _ = runner("paper")
    r.out = tmp_path
    r.session.advance(0.1)
    do(r, op="set", key="scenario.force.mean", value=30)
    r.session.advance(0.05)
    do(r, op="push", magnitude=40.0, direction=90.0, duration=0.02)
    r.session.advance(0.05)
    do(r, op="set", key="controller.alpha", value="25")
    r.session.advance(0.0503)
    folder = r.save()
    saved = sf.Recipe.from_file(folder / "recipe.toml")
    assert saved.sim.duration == pytest.approx(r.session.t) and len(saved.events) == 3
    rerun = saved.run()
    mine = np.load(folder / "result.npz")
    for key in ("t", "q", "lam", "tau"):
        assert np.array_equal(mine[key], getattr(rerun, key)), key
    assert rerun.lam.shape[0] == round(r.session.t / 0.001) + 1
    # and `view` replays the folder (here as its HTML export)
    from sliding_force.cli import main

    assert main(["view", str(folder), "--html", str(tmp_path / "view.html")]) == 0
    assert "MeshCat.Viewer" in (tmp_path / "view.html").read_text()


def test_the_page_shows_the_phase():
    r, _ = runner("paper_approach")
    assert r.snapshot()["phase"] == "approach"
    r.session.advance(0.5)
    assert r.snapshot()["phase"] == "slide"
    assert runner("paper")[0].snapshot()["phase"] is None
