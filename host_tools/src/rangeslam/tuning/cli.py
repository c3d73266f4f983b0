"""tune-profile: tune the core's parameters against ground-truth maps and write a profile."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..errors import InputError, RangeslamError

EPILOG = """examples:
  tune-profile --space paper5 --data intel.yaml --budget 60 --out profiles/hokuyo.yaml
  tune-profile --space my_space.yaml --data D.yaml --budget 100 --out P.yaml --workers 2 --report out/report
  tune-profile --space paper5 --data D.yaml --budget 100 --out P.yaml --resume        # continue a stopped study
  tune-profile --space paper5 --data D.yaml --budget 40 --out P.yaml --scheduler tcp://10.0.0.5:8786
  tune-profile --space paper5 --data D.yaml --budget 20 --out P.yaml --runner synthetic   # dry run, no core
  tune-profile --space carto.yaml --data D.yaml --budget 60 --out carto_best.yaml \
      --runner './run_carto.sh {profile} {log} {map_base}' --render-template carto.lua.in   # another system
  tune-profile --space paper5 --data D.yaml --budget 60 --out P.yaml --sign robot.key     # signed profile
  tune-profile transfer --space paper5 --data D.yaml --train intel,aces --validate csail --budget 40 --out T.yaml

The trial database and per-trial files go to --workdir (default: PROFILE.tuning/ beside --out).
Search spaces shipped: paper5 (the paper's five), graph12 (plus the local matcher), hector (the Hector
front-end), rbpf (the particle filter). See docs/tuning.md.
A command runner gets {profile} {log} {gt} {map} {map_pgm} {map_base} {traj} {workdir} {seed} {dataset}
{python}; it must write the map_server map {map}, which `rangeslam eval` scores against the data file's
ground truth. --render-template fills a configuration file's {{name}} placeholders with the trial's
parameters (an external space: `schema: external`, see docs/tuning.md).
"""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--space", required=True, help="search space YAML, or a shipped name (paper5, graph12, hector, rbpf)")
    p.add_argument("--data", required=True, type=Path, help="data file: logs and ground-truth maps")
    p.add_argument("--budget", required=True, type=int, help="trials (per training environment for transfer)")
    p.add_argument("--out", required=True, type=Path, help="profile YAML to write")
    p.add_argument("--workdir", type=Path, help="study directory (trial database, run outputs)")
    p.add_argument("--seed", type=int, default=0, help="master seed of the design and the optimiser")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    g.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://HOST:8786")
    p.add_argument("--resume", action="store_true", help="continue the study in --workdir")
    p.add_argument("--runner", default="slam",
                   help="slam (rangeslam run + eval), synthetic[:k=v,...] (test function), module:Class, "
                        "or a command template with placeholders, e.g. 'my_slam {profile} {log} {map}'")
    p.add_argument("--render-template", type=Path, metavar="FILE",
                   help="configuration template ({{name}} placeholders) a command runner's {profile} is "
                        "rendered from; the best parameters are also rendered beside --out")
    p.add_argument("--metric", choices=("chamfer_mean_m", "chamfer_median_m"),
                   help="overrides the data file's metric")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--sign", type=Path, metavar="KEY",
                   help="sign the written profile with this Ed25519 private key (rangeslam keygen), so a "
                        "provisioned device accepts it from push-profile as it is")
    p.add_argument("--sequence", type=int,
                   help="sequence number written into the profile (default with --sign: the current Unix "
                        "time, so a profile signed later is newer)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tune-profile", epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                description="Bayesian optimisation (Sobol design, then GP log-EI) of the SLAM "
                                            "core's parameters against ground-truth maps.")
    _common(p)
    p.add_argument("--report", type=Path, help="write report.md, report.html and plots to this directory")
    p.add_argument("--no-baseline", action="store_true",
                   help="skip the extra run of the default profile (Table II's 'default' columns)")
    return p


def build_transfer_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tune-profile transfer", epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                description="Tune on some datasets, validate on others: optima per environment "
                                            "with their dispersion, validation error against the default profile.")
    _common(p)
    p.add_argument("--train", required=True, help="comma-separated dataset names to tune on (one study each)")
    p.add_argument("--validate", required=True, help="comma-separated dataset names to validate on")
    p.add_argument("--report", type=Path, help="write transfer.md (the tables) to this directory")
    return p


def _setup(args: argparse.Namespace):
    from .data import check_files, load_data
    from .runners import make_runner
    from .space import load_space, resolve_data_bounds

    if args.budget < 1:
        raise InputError(f"--budget must be at least 1, got {args.budget}")
    if args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if args.sequence is not None and not 0 <= args.sequence <= 0xFFFFFFFF:
        raise InputError(f"--sequence must be in 0..4294967295, got {args.sequence}")
    args.sign_key = None
    if args.sign is not None:  # before the study: a bad key file must not cost hours of trials
        from ..profiles import signing

        args.sign_key = signing.load_private_key(args.sign)
        if args.sequence is None:
            import time

            args.sequence = int(time.time()) & 0xFFFFFFFF
    space = load_space(args.space)
    data = load_data(args.data, check_files=False)
    if args.metric:
        data.metric = args.metric
    if space.from_data:
        check_files(data)
        space = resolve_data_bounds(space, [d.log for d in data.datasets])
        for p in space.params:
            if p.name in space.from_data:
                print(f"{p.name}: range from the logs [{p.low:.6g}, {p.high:.6g}] (their own units)")
    runner = make_runner(args.runner, space, data, args.render_template)
    if getattr(runner, "needs_files", True):
        check_files(data)
    workdir = args.workdir or args.out.with_name(args.out.stem + ".tuning")
    return space, data, runner, workdir


def _tune(args: argparse.Namespace) -> int:
    from .engine import initial_design_size
    from .profile import write_profile
    from .report import write_report
    from .runners import CommandRunner
    from .study import Study

    space, data, runner, workdir = _setup(args)
    study = Study(space, data, runner, args.budget, workdir, args.seed, args.workers, args.scheduler,
                  args.resume, baseline=not args.no_baseline, progress=not args.quiet)
    res = study.run()
    best = res.best
    meta = {
        "space": space.name, "space_file": space.source, "budget": args.budget, "seed": args.seed,
        "trials": len(res.trials), "failed": sum(r.status == "failed" for r in res.trials),
        "datasets": [d.name for d in data.datasets], "metric": data.metric, "aggregate": data.aggregate,
        "error": {"predicted_m": res.predicted_mean, "predicted_sd_m": res.predicted_sd,
                  "observed_m": best.value, "observed_sem_m": best.sem, "trial": best.id},
    }
    if res.baseline is not None:
        meta["baseline_error_m"] = res.baseline.value
    write_profile(args.out, study.profile_params(best.params), data.sensor, meta, external=space.external,
                  sequence=args.sequence, sign_key=args.sign_key)
    print(f"best trial {best.id}: {data.metric} {best.value:.4g} (predicted {res.predicted_mean:.4g} "
          f"± {res.predicted_sd:.2g}); profile written to {args.out}")
    if isinstance(runner, CommandRunner) and runner.render is not None:
        cfg = runner.write_config(study.profile_params(best.params),
                                  args.out.with_name(f"{args.out.stem}.{runner.config_name()}"))
        print(f"best configuration rendered to {cfg}")
    for k in space.names:
        print(f"  {k} = {best.params[k]}")
    if args.report:
        md = write_report(res, space, data, initial_design_size(space.dim, args.budget), args.report)
        print(f"report: {md} (and report.html)")
    return 0


def _transfer(args: argparse.Namespace) -> int:
    from .profile import write_profile
    from .transfer import format_tables, run_transfer

    space, data, runner, workdir = _setup(args)
    train = [s for s in args.train.split(",") if s]
    validate = [s for s in args.validate.split(",") if s]
    res = run_transfer(space, data, runner, train, validate, args.budget, workdir, args.seed, args.workers,
                       args.scheduler, args.resume, progress=not args.quiet)
    tables = format_tables(res, space, data.metric)
    print(tables)
    meta = {"space": space.name, "budget_per_environment": args.budget, "seed": args.seed, "train": train,
            "validate": validate, "metric": data.metric,
            "dispersion_std_pct": {r["parameter"]: round(r["std_pct"], 2) for r in res.dispersion},
            "validation_m": {v: {k: e.value for k, e in d.items()} for v, d in res.validation.items()}}
    write_profile(args.out, {**data.base_profile, **space.fixed, **res.transferred}, data.sensor, meta,
                  external=space.external, sequence=args.sequence, sign_key=args.sign_key)
    print(f"transferred profile written to {args.out}")
    if args.report:
        args.report.mkdir(parents=True, exist_ok=True)
        (args.report / "transfer.md").write_text(f"# Transfer: {space.name}\n\n{tables}", encoding="utf-8")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # one BLAS thread: the GP's matrices are small and the cores belong to the SLAM runs
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    transfer = bool(argv) and argv[0] == "transfer"
    parser = build_transfer_parser() if transfer else build_parser()
    args = parser.parse_args(argv[1:] if transfer else argv)
    try:
        return _transfer(args) if transfer else _tune(args)
    except RangeslamError as exc:
        print(f"tune-profile: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tune-profile: interrupted; continue with --resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
