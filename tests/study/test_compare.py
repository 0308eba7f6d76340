"""``tbcstudy compare``: the PEM beside Monte Carlo with confidence intervals and the PEM's error in Monte-Carlo
standard errors, as a table and a figure; the intervals' coverage; a store without both designs refused."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from studyhelpers import make_study

import tbcstudy
from tbcstudy import cli
from tbcstudy.study.compare import CompareError, _bootstrap_std, compare_store, running_estimates
from tbcstudy.study.runner import run_study
from tbcstudy.study.spec import load_study
from tbcstudy.study.sweep import peaks


@pytest.fixture(scope="module")
def both(tmp_path_factory, client):
    """A store with the 9-point PEM and 200 Monte-Carlo runs of the magnitude on the stand-in."""
    url = tmp_path_factory.mktemp("compare") / "s.zarr"
    run_study(load_study(make_study(points=9, samples=200, thresholds=(0.004, 0.02))), url, client=client)
    return str(url)


def _row(df, variable, quantity, estimator="weighted points"):
    sel = df[(df.variable == variable) & (df.quantity == quantity) & (df.pem_estimator == estimator)]
    assert len(sel) == 1, (variable, quantity, estimator)
    return sel.iloc[0]


def test_compare_puts_the_pem_moments_beside_monte_carlo_with_intervals(both):
    df = compare_store(both)
    tree = tbcstudy.open_store(both)
    pem, mc = peaks(tree["pem"], ["lwrrd"]), peaks(tree["mc"], ["lwrrd"])
    xp, w = pem["lwrrd_peak"].values, pem["weight"].values / pem["weight"].values.sum()
    xm = mc["lwrrd_peak"].values
    mean = _row(df, "lwrrd", "mean")
    assert mean.pem == pytest.approx(np.sum(w * xp), rel=1e-12) and mean.mc == pytest.approx(xm.mean(), rel=1e-12)
    assert mean.mc_se == pytest.approx(xm.std(ddof=1) / np.sqrt(200), rel=1e-12)
    assert mean.mc_low < mean.mc < mean.mc_high and mean.units == "m" and mean.mc_runs == 200
    assert mean.pem_error_se == pytest.approx((mean.pem - mean.mc) / mean.mc_se, rel=1e-12)
    std = _row(df, "lwrrd", "std")
    assert std.pem == pytest.approx(np.sqrt(np.sum(w * (xp - np.sum(w * xp)) ** 2)), rel=1e-12)
    assert std.mc_low < std.mc < std.mc_high and std.mc_se > 0
    # the stand-in is a smooth function of the magnitude, which the 9-point rule integrates almost exactly:
    # its error must be within the Monte-Carlo noise of 200 runs
    assert abs(mean.pem_error_se) < 3.0 and abs(std.pem_error_se) < 3.0
    for r in (mean, std):
        assert abs(r.pem_rel_error) < 0.1


def test_compare_gives_exceedance_with_wilson_intervals_and_both_pem_estimates(both):
    df = compare_store(both)
    xm = peaks(tbcstudy.open_store(both)["mc"], ["lwrrd"])["lwrrd_peak"].values
    for c in (0.004, 0.02):
        points = _row(df, "lwrrd", f"P(peak > {c:g})")
        assert points.mc == pytest.approx(np.mean(xm > c), abs=1e-15)
        assert points.mc_low <= points.mc <= points.mc_high and points.mc_se > 0  # also where no run exceeds
        dens = _row(df, "lwrrd", f"P(peak > {c:g})", "polynomial density (order 4)")
        assert 0.0 <= dens.pem <= 1.0 and dens.mc == points.mc
    assert _row(df, "lwrrd", "P(peak > 0.02)").mc_low == 0.0  # the stand-in stays far below 20 mm
    hist = _row(df, "lwrrd", "mean(t)")
    assert 0.0 <= hist.pem_rel_error < 0.1 and hist.pem_error_se >= 0.0


def test_compare_command_prints_a_table_json_csv_and_writes_the_figure(both, tmp_path, capsys):
    assert cli.main(["compare", both, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["variable"] for r in rows} >= {"lwrrd", "carbody_acceleration"}
    assert cli.main(["compare", both, "--csv"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(table) == len(rows) and "pem_error_se" in table[0]
    out = tmp_path / "cmp"
    assert cli.main(["compare", both, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "pem_error_se" in captured.out.splitlines()[0]
    import matplotlib.image

    image = matplotlib.image.imread(out / "compare.png")
    assert image.shape[0] > 400 and image[..., :3].std() > 0.05  # drawn, not blank
    assert (out / "compare.csv").exists()


def test_compare_refuses_a_store_without_both_designs(tmp_path, client, capsys):
    url = str(tmp_path / "pem_only.zarr")
    run_study(load_study(make_study(points=3, samples=0)), url, client=client)
    with pytest.raises(CompareError, match="holds the design"):
        compare_store(url)
    assert cli.main(["compare", url]) == 2
    err = capsys.readouterr().err
    assert url in err and "needs a PEM (pem/) and a Monte-Carlo (mc/) design" in err
    assert cli.main(["compare", str(tmp_path / "missing.zarr")]) == 2


def test_compare_with_a_sweep_compares_each_point(tmp_path, client):
    study = make_study(points=5, samples=30)
    study["sweep"] = {"grid": {"train.speed_kmh": [200.0, 300.0]}}
    url = str(tmp_path / "s.zarr")
    run_study(load_study(study), url, client=client)
    df = compare_store(url, bootstrap=200)
    mean = df[(df.variable == "lwrrd") & (df.quantity == "mean")]
    assert list(mean.speed_kmh) == [200.0, 300.0] and list(mean.sweep_point) == [0, 1]
    assert list(mean.mc_runs) == [30, 30] and list(mean.pem_runs) == [5, 5]


def test_running_estimates_end_at_the_sample_moments():
    x = np.random.default_rng(3).lognormal(size=300)
    r = running_estimates(x)
    assert r["n"][0] == 2 and r["n"][-1] == 300
    assert r["mean"][-1] == pytest.approx(x.mean(), rel=1e-12) and r["std"][-1] == pytest.approx(x.std(ddof=1))
    assert r["mean"][9] == pytest.approx(x[:11].mean(), rel=1e-12)
    assert np.all(r["mean_low"] <= r["mean"]) and np.all(r["std"] <= r["std_high"])


def test_confidence_intervals_cover_the_true_moments_about_95_percent_of_the_time():
    # 400 normal samples of n = 60: the normal interval of the mean, the bootstrap and delta-method intervals
    # of the std should each cover the true value in about 95 % of them; 400 trials give a binomial standard
    # deviation of 1.1 %, and the std intervals of n = 60 undercover by a few percent (a known small-n bias)
    rng = np.random.default_rng(11)
    hits = np.zeros(3)
    trials = 400
    for _ in range(trials):
        x = rng.normal(2.0, 0.5, 60)
        r = running_estimates(x)
        hits[0] += r["mean_low"][-1] <= 2.0 <= r["mean_high"][-1]
        hits[1] += r["std_low"][-1] <= 0.5 <= r["std_high"][-1]
        lo, hi, _ = _bootstrap_std(x, 400, int(rng.integers(1 << 30)), 0.95)
        hits[2] += lo <= 0.5 <= hi
    coverage = hits / trials
    assert 0.92 <= coverage[0] <= 0.98, coverage
    assert 0.88 <= coverage[1] <= 0.98 and 0.88 <= coverage[2] <= 0.98, coverage


def test_compare_takes_the_monte_carlo_of_a_second_store_of_the_same_scenario(both, tmp_path, client, capsys):
    # a Gauss-rule PEM in its own store against the Monte Carlo of another (the campaign's layout)
    gauss = make_study(points=9, samples=0, thresholds=(0.004, 0.02))
    gauss["pem"]["rule"] = "gauss"
    url = str(tmp_path / "gauss.zarr")
    run_study(load_study(gauss), url, client=client)
    assert cli.main(["compare", url, "--mc", both, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    mean = next(r for r in rows if r["variable"] == "lwrrd" and r["quantity"] == "mean")
    xm = peaks(tbcstudy.open_store(both)["mc"], ["lwrrd"])["lwrrd_peak"].values
    pem = peaks(tbcstudy.open_store(url)["pem"], ["lwrrd"])
    w = pem["weight"].values / pem["weight"].values.sum()
    assert mean["pem_runs"] == 9 and mean["mc_runs"] == 200
    assert mean["mc"] == pytest.approx(xm.mean(), rel=1e-12)
    assert mean["pem"] == pytest.approx(np.sum(w * pem["lwrrd_peak"].values), rel=1e-12)
    # both Gauss rules integrate the smooth stand-in to within the Monte-Carlo noise
    assert abs(mean["pem_error_se"]) < 3.0


def test_compare_refuses_a_second_store_of_another_scenario(both, tmp_path, client, capsys):
    other = make_study(points=3, samples=0)
    other["scenario"]["train"]["speed_kmh"] = 300.0
    url = str(tmp_path / "other.zarr")
    run_study(load_study(other), url, client=client)
    assert cli.main(["compare", url, "--mc", both]) == 2
    err = capsys.readouterr().err
    assert "'scenario' differs" in err and url in err
    assert cli.main(["compare", both, "--mc", url]) == 2          # the second store has no mc/ design
    assert "as the Monte-Carlo store it needs a mc/ design" in capsys.readouterr().err


def test_error_in_standard_errors_over_time_ignores_times_where_runs_agree_to_rounding():
    # the moment histories of a per-time peak: the first 50 times every run is the same to rounding (before the
    # wave arrives), the last 50 they spread. The largest error in standard errors must come from the spread
    # times alone, whatever the rounding noise is.
    from tbcstudy.study.compare import _history_rows

    rng = np.random.default_rng(3)
    n_mc, n_t = 400, 100
    spread = np.r_[np.zeros(50), np.linspace(0.1, 1.0, 50)]
    qm = 1.0 + spread * rng.normal(size=(n_mc, n_t))
    qp = 1.0 + spread * np.array([[-1.0], [0.0], [1.0]]) * 1.2
    wp = np.array([1.0, 4.0, 1.0]) / 6.0
    informative = spread > 0
    m, se = qm.mean(axis=0), qm.std(axis=0, ddof=1) / np.sqrt(n_mc)
    expected = np.max(np.abs(wp @ qp - m)[informative] / se[informative])
    for noise_seed in (1, 2):
        noise = np.random.default_rng(noise_seed)
        qm_noisy = qm + np.where(informative, 0.0, 1e-16 * noise.normal(size=qm.shape))
        qp_noisy = qp + np.where(informative, 0.0, 1e-16 * noise.normal(size=qp.shape))
        rows = _history_rows("x", "m", qp_noisy, wp, qm_noisy, None, 3, n_mc)
        mean_row = next(r for r in rows if r["quantity"] == "mean(t)")
        assert mean_row["pem_error_se"] == pytest.approx(expected, rel=1e-9)
