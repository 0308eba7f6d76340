"""A standing train on the local track (seed Sec. 4.1's rig, speed 0) converges at every step: in 0.3.0 the rail-force
iteration cycled there (creep damping f22 / V against the light rail, the creep saturating within the step), and
92 % of the steps ended at the Newton cap with a residual of 0.2."""

from pathlib import Path

from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.simulate import simulate_core

CONFIG = Path(__file__).resolve().parents[2] / "workflows" / "configs" / "sec41.toml"


def test_standing_train_on_the_local_track_converges_at_every_step():
    s = load_scenario(CONFIG, **{"earthquake.sine_frequency_hz": 0.5, "earthquake.sine_amplitude_m": 0.32,
                                 "solver.duration_s": 0.3, "solver.dt_s": 2e-4, "solver.tolerance": 1e-6})
    c = simulate_core(s, confirm_every=1).counters
    assert c["not_converged_steps"] == 0 and c["local_track_not_converged"] == 0
    assert c["max_residual"] <= 1e-6 and c["iterations_per_step"] < 2.0
