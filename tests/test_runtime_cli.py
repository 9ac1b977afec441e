"""The CLIs: ``python -m runway_rl.guide`` against SITL vehicles over 127.0.0.1 (10x real
time), config errors, and plotting a flight log."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from runtime_support import outdoor2q, reference, start_of

from runway_rl.envs import preset
from runway_rl.runtime.clock import RealClock
from runway_rl.runtime.flight_log import main as plot_log
from runway_rl.runtime.flight_log import read_flight
from runway_rl.runtime.sim_vehicles import SimVehicles

ROOT = Path(__file__).resolve().parents[1]
SCALE = 3.0  # mission seconds per wall second in the two-process test
CONF = str(ROOT / "conf")


def _compose(name, overrides):
    with initialize_config_dir(CONF, version_base=None):
        return compose(name, overrides=overrides)


def test_guide_cli_flies_sitl_vehicles_in_accelerated_real_time(tmp_path):
    """Two processes, one wall clock each, 3x real time: the planner's indoor 2Q inspection
    completes about when it does in-process; the vehicles end held. (The outdoor 2Q
    flights are the lockstep tests'.)"""
    log = tmp_path / "flight.jsonl"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "runway_rl.guide", "+experiment=indoor2q", "guidance=planner",
         "listen=127.0.0.1:0", f"time_scale={SCALE}", f"log={log}",
         f"hydra.run.dir={tmp_path}/h"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        port, lines, t_end = None, [], time.monotonic() + 120
        while port is None and time.monotonic() < t_end:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "ground station listening on 127.0.0.1:" in line:
                port = int(line.split("127.0.0.1:")[1].split()[0])
        assert port is not None, "".join(lines)
        cfg = preset("indoor", n_agents=2, dynamics="dynamics")
        vehicles = SimVehicles(cfg, ("127.0.0.1", port), start_of(cfg, 0), RealClock(SCALE))
        out = {}
        thread = threading.Thread(target=lambda: out.update(vehicles.run(
            60.0, should_stop=lambda: proc.poll() is not None)))
        thread.start()
        rest, _ = proc.communicate(timeout=120)
        thread.join(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines.append(rest)
    assert proc.returncode == 0, "".join(lines)
    summary = json.loads(rest.strip().splitlines()[-1])["guide"]
    assert summary["reason"] == "inspected" and summary["failures"] == []
    # two free-running clocks, 67 ms wall per tick: the vehicles keep their steps away from
    # the setpoints' arrivals (SimVehicles.run), so a command misses its step only when a
    # stall outlasts that margin; under load (here: 4 runnable processes on 2 cores, the
    # test niced) that costs 0-3 ticks. The exact comparison is the lockstep tests' job.
    from runway_rl.guidance import make_guidance

    in_process = float(reference(make_guidance("planner", cfg), cfg, start_of(cfg, 0))
                       .done_time[0])
    assert summary["solve_time"] == pytest.approx(in_process, abs=2.0)
    assert summary["bad_total"] == 0
    vehicles.take_setpoints()
    assert all(vehicles.holding)  # the hold on exit reached every quad
    vehicles.close()
    flight = read_flight(log)
    assert not bool(flight.done_time.isnan().any()) and flight.inspect_time.isfinite().all()


def test_flight_log_plots_like_a_simulated_flight(tmp_path):
    from runtime_support import fly

    from runway_rl.guidance import make_guidance

    cfg = outdoor2q()
    fly(make_guidance("planner", cfg), cfg, start_of(cfg, 15), tmp_path, failures=[[0, 8.0]])
    plot_log([str(tmp_path / "flight.jsonl"), "--png", str(tmp_path / "traj.png")])
    assert (tmp_path / "traj.png").stat().st_size > 10_000
    assert (tmp_path / "traj.pdf").is_file()


@pytest.mark.parametrize("overrides, words", [
    (["failure_timeout=0"], "failure_timeout must be a finite number > 0"),
    (["+experiment=outdoor2q"], "guidance=learned needs run="),
    (["guidance=wander"], "guidance must be one of"),
    (["run=results/outdoor2q", "policy=tflite"], "policy must be one of"),
    (["+experiment=outdoor2q", "guidance=planner", "transport=can"], "transport must be"),
    (["+experiment=outdoor2q", "guidance=planner", "listen=nowhere"], "listen must be"),
    (["+experiment=outdoor2q", "guidance=planner", "vehicles=[1,2,3]"], "one system id per"),
    (["run=results/indoor1q", "guidance=rollout", "rollout_budget=0"],
     "rollout_budget must be a finite number > 0"),
    (["run=results/indoor1q", "guidance=rollout", "rollout_budget=0.7"],
     "rollout_budget must be < 0.5 of a tick"),
    (["+experiment=outdoor2q", "guidance=planner", "no_new_state=guess"],
     "no_new_state must be one of"),
    (["+experiment=outdoor2q", "guidance=planner", "predict_max=0"], "predict_max must be >= 1"),
    (["+experiment=outdoor2q", "guidance=planner", "setpoint_copies=0"],
     "setpoint_copies must be >= 1"),
])
def test_bad_guide_configs_are_refused_naming_the_key(overrides, words, tmp_path):
    from runway_rl.guide import build

    cfg = _compose("guide", overrides + [f"log={tmp_path}/f.jsonl"])
    with pytest.raises(ValueError, match=words):
        build(cfg, tmp_path)


@pytest.mark.parametrize("overrides, words", [
    (["failures=[[0,20.0,exploded]]"], "failure mode must be one of"),
    (["failures=[[5,20.0]]"], "failure quad must be in"),
    (["link.drop_rate=1.5"], "link.drop_rate must lie in"),
    (["link.drop_on=sideways"], "link.drop_on must be one of"),
    (["link.outages=[[0,5.0,2.0]]"], "start <= end"),
    (["start=[[0,0]]"], "start must be 2 finite"),
    (["time_scale=-1"], "time_scale must be"),
])
def test_bad_sitl_configs_are_refused_naming_the_key(overrides, words):
    from runway_rl.sitl import build

    cfg = _compose("sitl", ["+experiment=outdoor2q", "ground=127.0.0.1:9"] + overrides)
    with pytest.raises(ValueError, match=words):
        build(cfg)


def test_unknown_keys_fail_at_composition():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException, match="failure_timout"):
        _compose("guide", ["failure_timout=2"])


def test_the_lookahead_at_the_ground_station_gets_its_share_of_the_tick(tmp_path):
    """guide guidance=rollout: rollout_budget (a share of the tick, dt / time_scale wall s;
    0.25 by default) becomes the lookahead's budget per decision; null leaves it unlimited."""
    from runway_rl.guide import build

    for extra, want in ((["time_scale=4"], 0.25 * 0.2 / 4), (["rollout_budget=0.4"], 0.4 * 0.2),
                        (["rollout_budget=null"], None)):
        cfg = _compose("guide", ["run=results/indoor1q", "guidance=rollout", "listen=127.0.0.1:0",
                                 f"log={tmp_path}/f.jsonl"] + extra)
        loop, link = build(cfg, tmp_path)
        link.close()
        budget = loop.guidance.budget_s
        assert budget == pytest.approx(want) if want is not None else budget is None
