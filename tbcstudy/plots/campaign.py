"""Figures of the issue-16 campaigns (matplotlib only): PEM against Monte Carlo, variance shares, multi-stripe
fragility and the safety map. Each panel function takes data and an optional ``ax`` and returns the ax; each
``*_figure`` lays panels out and returns the figure; :func:`save` writes a PNG without the varying metadata.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

PNG_METADATA = {"Software": None}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _ax(ax, size=(6.4, 4.0)):
    if ax is None:
        _, ax = _plt().subplots(figsize=size, layout="constrained")
    return ax


def save(fig, path) -> str:
    """Write ``fig`` as PNG (110 dpi) and close it; returns the path as a string."""
    fig.savefig(path, dpi=110, metadata=PNG_METADATA)
    _plt().close(fig)
    return str(path)


# ----------------------------------------------------------------------------------------- PEM against MC


def pem_error(labels: Sequence[str], z: Sequence[float], *, z_limit: float = 2.0, ax=None, title: str = ""):
    """One row per comparison: the PEM's error in Monte-Carlo standard errors, the +-z_limit band shaded.
    Errors beyond +-50 are drawn at the edge with their value written."""
    ax = _ax(ax, (7.5, 0.28 * len(labels) + 1.2))
    z = np.asarray(z, dtype=float)
    y = np.arange(len(labels))[::-1]
    clip = 50.0
    ax.axvspan(-z_limit, z_limit, color="C2", alpha=0.15, lw=0, label=f"|error| <= {z_limit:g} SE: good enough")
    ax.axvline(0.0, color="0.5", lw=0.8)
    good = np.abs(z) <= z_limit
    zc = np.clip(z, -clip, clip)
    ax.scatter(zc[good], y[good], color="C2", s=18, zorder=3)
    ax.scatter(zc[~good], y[~good], color="C3", s=18, zorder=3, label="not good enough")
    for yi, zi in zip(y, z, strict=True):
        if math.isfinite(zi) and abs(zi) > clip:
            ax.annotate(f"{zi:.0f}", (np.sign(zi) * clip, yi), xytext=(-3 if zi > 0 else 3, 0),
                        textcoords="offset points", ha="right" if zi > 0 else "left", va="center", fontsize=6)
    ax.set_yticks(y, labels, fontsize=6.5)
    ax.set_xlim(-clip * 1.05, clip * 1.05)
    ax.set_xscale("symlog", linthresh=2.0)
    ticks = [-50, -10, -2, 0, 2, 10, 50]
    ax.set_xticks(ticks, [str(v) for v in ticks])
    ax.set_xlabel("(PEM - Monte Carlo) / Monte-Carlo standard error (1)")
    ax.set_title(title, fontsize="medium")
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return ax


def pem_error_figure(df, *, z_limit: float = 2.0, title: str = "", variables=("lwrrd",)):
    """The PEM errors of the rows of a pem_vs_mc table (columns case, estimator, variable, quantity,
    pem_error_se) for ``variables``, one panel per case."""
    plt = _plt()
    sel = df[df.variable.isin(list(variables))]
    cases = list(dict.fromkeys(sel.case))
    heights = [max(2.0, 0.2 * int((sel.case == c).sum()) + 1.0) for c in cases]
    fig, axes = plt.subplots(len(cases), 1, figsize=(8.5, sum(heights)), layout="constrained", squeeze=False,
                             height_ratios=heights)
    for ax, case in zip(axes[:, 0], cases, strict=True):
        part = sel[sel.case == case]
        labels = [f"{r.estimator}: {r.variable} {r.quantity}" for r in part.itertuples()]
        pem_error(labels, part.pem_error_se.to_numpy(dtype=float), z_limit=z_limit, ax=ax, title=f"{case}")
    fig.suptitle(title, fontsize="medium")
    return fig


def variance_shares(shares, *, interval: Mapping | None = None, ax=None, title: str = "", labels=None):
    """Bars of the variance components' shares (components / total variance) with optional 90 % intervals.

    shares : (n,) shares; interval : {"components": (n, 2)} or None; labels : (n,) factor-set names
    """
    ax = _ax(ax)
    s = np.asarray(shares, dtype=float)
    x = np.arange(s.size)
    ax.bar(x, s, color=["C0" if " x " not in lab else "C1" for lab in labels], alpha=0.8)
    if interval is not None:
        lo, hi = interval[:, 0], interval[:, 1]
        ax.errorbar(x, s, yerr=[np.maximum(s - lo, 0), np.maximum(hi - s, 0)], fmt="none", ecolor="k", capsize=3,
                    lw=1, label="90 % bootstrap interval")
        ax.legend(fontsize="small")
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize="small")
    ax.set_ylabel("share of the variance (1)")
    ax.set_title(title, fontsize="medium")
    return ax


def variance_share_figure(results: Mapping, *, title: str = ""):
    """One panel per response: ``results`` maps a response name to a tbcstudy.stochastic.VarianceShares."""
    plt = _plt()
    names = list(results)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 4.2), layout="constrained", squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        r = results[name]
        labels = [" x ".join(r.names[j] for j in s) for s in r.subsets]
        iv = r.interval(0.90)["components"] if r.bootstrap.size else None
        variance_shares(r.components / r.variance, interval=iv, ax=ax, labels=labels,
                        title=f"peak {name} (std {math.sqrt(max(r.variance, 0.0)):.3g})")
    fig.suptitle(title, fontsize="medium")
    return fig


def conditional_mean_figure(magnitude, y, *, fixed_magnitude=None, fixed_peak=None, title: str = "",
                            scale: float = 1.0, ylabel: str = ""):
    """E[peak | magnitude] over the waves and irregularities of a crossed design (mean and 10-90 % of the runs
    at each magnitude point), and the single fixed-wave runs.

    magnitude : (n,) points; y : (n, n_wave, n_irr) peaks; fixed_* : (m,) magnitude and peak of fixed-wave runs
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    flat = np.asarray(y, dtype=float).reshape(len(magnitude), -1) * scale
    order = np.argsort(magnitude)
    m = np.asarray(magnitude)[order]
    flat = flat[order]
    ax.fill_between(m, np.quantile(flat, 0.1, axis=1), np.quantile(flat, 0.9, axis=1), color="C0", alpha=0.2, lw=0,
                    label=f"10-90 % of the {flat.shape[1]} waves x irregularities")
    ax.plot(m, flat.mean(axis=1), "o-", color="C0", label="mean over waves and irregularities")
    if fixed_magnitude is not None:
        o = np.argsort(fixed_magnitude)
        ax.plot(np.asarray(fixed_magnitude)[o], np.asarray(fixed_peak)[o] * scale, "s--", color="C3", ms=4,
                label="the one fixed wave and irregularity")
    ax.set_xlabel("magnitude (1)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    ax.legend(fontsize="small")
    return fig


# ------------------------------------------------------------------------------------------------ fragility


def stripe_fragility(result, *, x=None, ax=None, color="C0", label: str = "", confidence: float = 0.90):
    """A multi-stripe fit (tbcstudy.stochastic.fragility.StripeFragility): the observed fraction per stripe
    (marker size ~ runs) and, if fitted, the lognormal curve with its bootstrap band."""
    ax = _ax(ax)
    x = np.linspace(0.02, max(1.05, float(np.max(result.levels))), 200) if x is None else x
    ax.scatter(result.levels, result.fraction(), s=8 + 0.5 * result.trials, color=color, zorder=3,
               label=f"{label}: fraction per stripe" if label else "fraction per stripe")
    if result.fit is not None:
        p, lo, hi = result.band(x, confidence)
        ax.plot(x, p, color=color, lw=1.5, label=f"{label}: lognormal MLE (median {result.fit.theta:.3g} g, "
                f"beta {result.fit.beta:.2f})")
        ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0, label=f"{confidence:.0%} bootstrap band")
    return ax


def lhs_fragility(assessment, *, intensity=None, failed=None, x=None, ax=None, color="C1", label: str = "",
                  confidence: float = 0.90):
    """A one-run-per-intensity fit (tbcstudy.stochastic.FragilityAssessment, e.g. of the Latin-hypercube study):
    the runs as ticks at 0 / 1 and, if fitted, the curve with its case-bootstrap band."""
    ax = _ax(ax)
    x = np.linspace(0.02, 1.05, 200) if x is None else x
    if intensity is not None:
        ax.plot(intensity, np.asarray(failed, dtype=float) * 1.04 - 0.02, "|", color=color, alpha=0.5, ms=6)
    if assessment.fit is not None:
        p, lo, hi = assessment.fit.band(x, confidence, method="bootstrap")
        ax.plot(x, p, color=color, lw=1.5, ls="--", label=f"{label}: lognormal MLE (median "
                f"{assessment.fit.theta:.3g} g, beta {assessment.fit.beta:.2f})")
        ax.fill_between(x, lo, hi, color=color, alpha=0.15, lw=0, label=f"{label}: {confidence:.0%} band")
    else:
        import textwrap

        ax.plot([], [], color=color, ls="--", label=textwrap.fill(f"{label}: {assessment.message}", 55))
    return ax


def fragility_figure(panels: Sequence[Mapping], *, title: str = "", xlabel: str = "lateral PGA (g)"):
    """One panel per event. Each panel: {"title", "stripes": StripeFragility, "lhs": FragilityAssessment or None,
    "lhs_intensity", "lhs_failed"}."""
    plt = _plt()
    import textwrap

    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 6.4), layout="constrained", squeeze=False)
    for ax, p in zip(axes[0], panels, strict=True):
        stripe_fragility(p["stripes"], ax=ax, label="stripes")
        if p["stripes"].fit is None:
            ax.plot([], [], color="C0", label=textwrap.fill(f"stripes: {p['stripes'].message}", 55))
        if p.get("lhs") is not None:
            lhs_fragility(p["lhs"], intensity=p.get("lhs_intensity"), failed=p.get("lhs_failed"), ax=ax,
                          label="Latin hypercube")
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlim(0.0, 1.05)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("probability of the event (1)")
        ax.set_title(p["title"], fontsize="medium")
        ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.suptitle(title, fontsize="medium")
    return fig


# ----------------------------------------------------------------------------------------------- safety map


def probability_map(speed, pga, prob, *, ax=None, title: str = "", levels=(0.01, 0.05, 0.1, 0.2, 0.5, 0.9),
                    limit_speed=None, limit_pga=None, criterion_label: str = ""):
    """Filled contours of a probability over (speed, PGA) with the run grid as dots and, optionally, the
    operator's speed limit as a step line.

    speed : (n_speed,) km/h; pga : (n_pga,) g; prob : (n_speed, n_pga)
    """
    ax = _ax(ax)
    plt = _plt()
    P = np.asarray(prob, dtype=float).T   # (pga, speed) for contourf(x=speed, y=pga)
    fill = ax.contourf(speed, pga, P, levels=np.linspace(0, 1, 11), cmap="RdYlGn_r", vmin=0, vmax=1)
    if len(speed) > 1 and len(pga) > 1:
        lines = ax.contour(speed, pga, P, levels=list(levels), colors="k", linewidths=0.7)
        ax.clabel(lines, fmt="%.2g", fontsize=7)
    S, G = np.meshgrid(speed, pga)
    ax.plot(S.ravel(), G.ravel(), ".", color="0.3", ms=2)
    if limit_speed is not None:
        ok = np.isfinite(np.asarray(limit_speed, dtype=float))
        ax.plot(np.asarray(limit_speed)[ok], np.asarray(limit_pga)[ok], "o-", color="b", lw=1.8, ms=4,
                label=criterion_label)
        if criterion_label:
            ax.legend(fontsize="x-small", loc="upper right")
    plt.colorbar(fill, ax=ax, label="probability (1)")
    ax.set_xlabel("train speed (km/h)")
    ax.set_ylabel("lateral PGA (g)")
    ax.set_title(title, fontsize="medium")
    return ax


def safety_map_figure(speed, pga, probs: Mapping[str, np.ndarray], *, title: str = "", limits=None,
                      criterion_label: str = ""):
    """One contour panel per event; ``limits`` (speed_limit (n_pga,), pga (n_pga,)) drawn on the panel of the
    criterion's event (the key ``limits_on``)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(probs), figsize=(5.2 * len(probs), 4.4), layout="constrained", squeeze=False)
    for ax, (name, p) in zip(axes[0], probs.items(), strict=True):
        lim = limits if limits is not None and limits.get("on") == name else None
        probability_map(speed, pga, p, ax=ax, title=name,
                        limit_speed=None if lim is None else lim["speed"],
                        limit_pga=None if lim is None else lim["pga"], criterion_label=criterion_label)
    fig.suptitle(title, fontsize="medium")
    return fig
