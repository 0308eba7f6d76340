"""Command line: ``tbcstudy demo | simulate | study | status | report | runs | compare | params | modes``.

Thin by design: parse, call the library, print, map errors to exit codes (0 ok, 1 a run or study failed,
2 bad input).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _bad_input(message: str) -> int:
    print(f"tbcstudy: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _load(path: str, sets: list[str] | None):
    from tbcstudy.core.model.scenario import load_scenario, parse_set_options
    from tbcstudy.study.spec import read_toml

    read_toml(path)  # not UTF-8, not TOML, a TOML date: the file, key and value, not a traceback
    return load_scenario(path, **parse_set_options(sets or []))


# --------------------------------------------------------------------------------------------------- params
def cmd_params(args) -> int:
    from tbcstudy.core import params

    lib = params.library()
    if args.name is None:
        by_kind: dict[str, list[str]] = {}
        for name, e in lib.items():
            by_kind.setdefault(e.kind, []).append(name)
        print("Parameter library (tbcstudy/params/*.toml); `tbcstudy params NAME` prints one entry.")
        width = max(len(n) for n in lib)
        for kind in sorted(by_kind):
            print(f"\n{kind}:")
            for name in by_kind[kind]:
                print(f"  {name:<{width}}  {lib[name].description}")
        return EXIT_OK
    try:
        e = params.get(args.name)
    except params.ParameterLibraryError as exc:
        return _bad_input(str(exc))
    print(f"{e.name}  ({e.kind}, {e.file})")
    if e.description:
        print(e.description)
    width = max((len(k) for k in e.parameters), default=10)
    print()
    for p in e.parameters.values():
        value = p.value if not isinstance(p.value, list) or len(p.value) <= 6 else \
            f"[{', '.join(map(str, p.value[:5]))}, ... ({len(p.value)} values)]"
        flag = "" if p.status in ("sourced", "seed") else f"  [{p.status}]"
        print(f"  {p.name:<{width}} = {value}{flag}")
        print(f"  {'':<{width}}   source: {p.source}" + (f"; note: {p.note}" if p.note else ""))
    srcs = params.sources()
    used = sorted({k for p in e.parameters.values() for k in srcs if k in p.source})
    if used:
        print("\nSources:")
        for k in used:
            print(f"  {k}: {srcs[k]}")
    return EXIT_OK


# ---------------------------------------------------------------------------------------------------- modes
def cmd_modes(args) -> int:
    from tbcstudy.api import modes

    s = _load(args.scenario, args.set)
    ds = modes(s, part=args.part, n=args.n)
    print(f"Natural frequencies of the {args.part} ({ds.attrs.get('boundary', s.source)}):")
    vehicle = ds.coords.get("vehicle")
    last = None
    for i in range(ds.sizes["mode"]):
        if vehicle is not None and vehicle.values[i] != last:
            last = vehicle.values[i]
            print(f"\n  {last}:")
        print(f"  {int(ds['mode'][i]):>4}  {float(ds['frequency'][i]):9.3f} Hz  {ds['description'].values[i]}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------------- simulate
def _summary(ds, wall: float) -> str:
    import numpy as np

    steps = ds.attrs.get("solver_steps", ds.attrs.get("steps", ds.sizes.get("time", 0)))
    lines = [f"status: {ds.attrs.get('status', '?')}   wall time: {wall:.1f} s   time steps: {steps}   "
             f"simulated: {float(ds['time'][-1]):.3f} s"]
    if "solver_realtime_factor" in ds.attrs:
        lines[0] += f"   realtime factor: {float(ds.attrs['solver_realtime_factor']):.2f}"
    if ds.attrs.get("summary_derailed"):
        a = ds.attrs
        lines.append(f"derailed: wheel {a.get('summary_derailment_wheel')} (car {a.get('summary_derailment_vehicle')}, "
                     f"wheelset {a.get('summary_derailment_wheelset')}, {a.get('summary_derailment_side')}) at "
                     f"{float(a.get('summary_derailment_time_s')):.4f} s by {a.get('summary_derailment_mechanism')}; "
                     "the run ended there")

    def peak(name, unit, scale=1.0):
        if name in ds:
            v = np.asarray(ds[name].values, dtype=float)
            if np.isfinite(v).any():
                lines.append(f"peak {name}: {np.nanmax(np.abs(v)) * scale:.4g} {unit}")

    peak("lwrrd", "mm", 1e3)
    peak("derailment_factor", "1")
    peak("offload_factor", "1")
    if "carbody_acceleration" in ds:
        a = ds["carbody_acceleration"]
        for d in a["direction"].values:
            lines.append(f"peak car-body acceleration ({d}): {float(np.nanmax(np.abs(a.sel(direction=d)))):.4g} "
                         "m s-2")
    if "contact_state" in ds:
        detached = (np.asarray(ds["contact_state"].values) == 2)
        lines.append(f"contact losses: {int(detached.any(axis=0).sum())} of {detached.shape[1]} wheels detached "
                     f"at some time ({int(detached.sum())} wheel-steps)")
    if "lwrrd_first_crossing_s" in ds:
        first = np.asarray(ds["lwrrd_first_crossing_s"].values, dtype=float)
        lines.append("first LWRRD threshold crossing: " + (f"{np.nanmin(first):.3f} s" if np.isfinite(first).any()
                                                           else "none"))
    for name, label in (("qp_exceedance_s", "Q/P"), ("offload_exceedance_s", "offload")):
        if name in ds:
            lines.append(f"time above the {label} limit ({ds.attrs.get('summary_standard', 'standard')}): "
                         f"{float(np.nanmax(ds[name].values)):.3f} s (worst wheel)")
    peak("bridge_displacement", "mm", 1e3)
    peak("bridge_acceleration", "m s-2")
    return "\n".join(lines)


def cmd_simulate(args) -> int:
    from tbcstudy.api import simulate

    s = _load(args.scenario, args.set)
    if args.out and not (args.out.endswith(".zarr") or args.out.endswith(".nc")):
        return _bad_input(f"--out {args.out!r}: allowed: a path ending in .zarr or .nc")
    if args.out and Path(args.out).exists() and not args.overwrite:
        return _bad_input(f"--out {args.out!r} exists; a finished result is never overwritten silently "
                          "(pass --overwrite to replace it)")
    bar = _ProgressBar("simulate")
    t0 = time.perf_counter()
    ds = simulate(s, progress=bar.update)
    bar.close()
    wall = time.perf_counter() - t0
    print(_summary(ds, wall))
    if args.out:
        from tbcstudy.data.store import write_dataset

        write_dataset(ds, args.out, overwrite=args.overwrite)
        print(f"written: {args.out}")
    from tbcstudy.data.schema import is_finished

    return EXIT_OK if is_finished(ds.attrs.get("status", "ok")) else EXIT_FAILED


# ---------------------------------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    from tbcstudy.demo import run_demo

    if args.workers < 1:
        return _bad_input(f"--workers {args.workers}: allowed >= 1 (the demo's runs need at least one worker)")
    return run_demo(out_dir=args.out, workers=args.workers)


class _ProgressBar:
    """A stderr progress bar fed with fractions in [0, 1]: redrawn in place on a terminal, a line every
    ``every_s`` seconds otherwise (a log, CI)."""

    def __init__(self, label: str, every_s: float = 10.0, stream=None):
        self.stream = stream or sys.stderr
        self.label, self.t0, self.last, self.every_s = label, time.perf_counter(), -1.0, every_s
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._printed = -1e9
        self._shown = False

    def update(self, fraction: float) -> None:
        now = time.perf_counter()
        if self.tty and fraction - self.last < 0.01:
            return
        if not self.tty and now - self._printed < self.every_s:
            return
        self.last, self._printed = fraction, now
        elapsed = now - self.t0
        eta = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
        n = int(30 * fraction)
        text = f"{self.label} [{'#' * n}{'.' * (30 - n)}] {100 * fraction:5.1f}%  ETA {eta:5.0f} s"
        self.stream.write(("\r" + text) if self.tty else (text + "\n"))
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self.tty and self._shown:
            self.stream.write("\n")


# ---------------------------------------------------------------------------------------------------- main
# commands that need neither the study layer nor dask/zarr: their parser skips registering the study commands
# (which imports zarr and xarray, about a second), so that a lone `tbcstudy simulate` starts at once
CORE_COMMANDS = ("demo", "simulate", "params", "modes")


def build_parser(*, study_commands: bool = True) -> argparse.ArgumentParser:
    from tbcstudy import __version__

    p = argparse.ArgumentParser(prog="tbcstudy", description="Seismic running-safety assessment of "
                                "high-speed trains on bridges (train-track-bridge coupled model + PEM/MC).")
    p.add_argument("--version", action="version", version=f"tbcstudy {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser(
        "demo", help="the embedded default study (seed Sec. 4.4, 9 PEM runs) with its report",
        description="Runs the embedded default study - the seed paper's Sec. 4.4 point-estimate study: the "
        "ICE-3 train (4 cars, 250 km/h) on the 3-span 32 m bridge (workflows/configs/sec44.toml), a truncated "
        "Gutenberg-Richter magnitude mapped to the PGA by attenuation, 9 Gauss-Hermite runs of the coupled "
        "solver - on a local dask cluster, into OUT/demo.zarr (resumable: a second call redoes nothing), then "
        "writes its report (figures, tables) into OUT/demo_report/. It takes a few minutes with 2 workers. "
        "The study file is tbcstudy/studies/demo.toml.",
        epilog="exit codes: 0 all runs ok; 1 a run failed; 2 bad input")
    d.add_argument("--out", default="results", help="output folder (default: results)")
    d.add_argument("--workers", type=int, default=2, help="local dask workers, >= 1 (default 2)")
    d.set_defaults(func=cmd_demo)

    s = sub.add_parser("simulate", help="one deterministic run with a one-screen summary")
    s.add_argument("scenario")
    s.add_argument("--out", help="FILE.zarr or FILE.nc")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    s.set_defaults(func=cmd_simulate)

    pa = sub.add_parser("params", help="list the parameter library or print one entry with its sources")
    pa.add_argument("name", nargs="?")
    pa.set_defaults(func=cmd_params)

    m = sub.add_parser("modes", help="natural frequencies with mode descriptions")
    m.add_argument("scenario")
    m.add_argument("--part", choices=("bridge", "vehicle"), default="bridge")
    m.add_argument("-n", type=int, default=10)
    m.add_argument("--set", action="append", metavar="KEY=VALUE")
    m.set_defaults(func=cmd_modes)

    try:
        if not study_commands:
            raise ImportError("not asked for")
        from tbcstudy.study.cli import register
    except ImportError:  # the study layer is optional for the core commands
        register = None
    if register is not None:
        register(sub)
        from tbcstudy.study import compare, sweep

        sweep.register(sub)    # tbcstudy runs
        compare.register(sub)  # tbcstudy compare
    return p


def _is_bad_input(exc: BaseException) -> bool:
    from tbcstudy.core.model.scenario import ScenarioError
    from tbcstudy.core.params import ParameterLibraryError

    kinds: tuple = (ScenarioError, ParameterLibraryError)
    spec = sys.modules.get("tbcstudy.study.spec")     # not loaded: nothing raised a StudyError
    if spec is not None:
        kinds += (spec.StudyError,)
    return isinstance(exc, kinds)


def main(argv: list[str] | None = None) -> int:
    # before numpy is loaded: one BLAS thread, so that a run's bytes are those of the same run in a study
    from tbcstudy.core.jit import pin_blas_threads

    pin_blas_threads(1)
    argv = sys.argv[1:] if argv is None else list(argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(study_commands=first not in CORE_COMMANDS)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if _is_bad_input(exc):
            return _bad_input(str(exc))
        raise


if __name__ == "__main__":
    raise SystemExit(main())
