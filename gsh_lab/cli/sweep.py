"""``gsh-lab sweep``: many runs of one protocol, varied, into one HDF5 file."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from gsh_lab.cli.options import (
    EXIT_BREAKDOWN,
    EXIT_INTERRUPTED,
    check_output_path,
    fail_input,
    handles_input_errors,
)
from gsh_lab.progress import SweepProgress

#: seconds to wait for a Dask scheduler given with --scheduler
SCHEDULER_TIMEOUT = 10


def _client(scheduler, dask_local):
    """A Dask client (and the local cluster it runs on, if any)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        fail_input("--scheduler/--dask-local need Dask: pip install 'gsh-lab[dask]'")
    if dask_local is not None:
        cluster = LocalCluster(n_workers=dask_local, threads_per_worker=1,
                               dashboard_address=None)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        fail_input(f"--scheduler {scheduler!r}: no Dask scheduler answered within "
                   f"{SCHEDULER_TIMEOUT} s ({type(exc).__name__})")


@click.command()
@click.argument("sweep_file", metavar="SWEEP.yaml", type=click.Path(path_type=Path))
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HDF5 file to write (every run, and a /summary table).")
@click.option("-j", "--jobs", type=int, default=None,
              help="Local worker processes [default: every core].")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Run on a Dask distributed scheduler (e.g. tcp://host:8786).")
@click.option("--dask-local", "dask_local", type=int, default=None, metavar="N",
              help="Start a Dask LocalCluster with N worker processes and run on it.")
@click.option("--seed", type=int, default=None,
              help="Seed of latin_hypercube / random designs; overrides the sweep file's.")
@click.option("--resume", is_flag=True,
              help="Continue an interrupted sweep: run only the runs its journal lacks.")
@click.option("--overwrite", is_flag=True,
              help="Replace an existing output (and discard a journal unless --resume).")
@click.option("--chunk", type=int, default=None, metavar="N",
              help="Runs per worker task [default: up to 100, about two tasks per worker, "
                   "shrinking towards the end].")
@click.option("-q", "--quiet", is_flag=True, help="No progress line; only problems.")
@handles_input_errors
def sweep(sweep_file, output, jobs, scheduler, dask_local, seed, resume, overwrite, chunk,
          quiet):
    """Run every run of SWEEP.yaml (see docs/sweep.md) into one HDF5 file.

    A run that cannot be built or breaks down is recorded with its reason and does not
    stop the sweep; the exit code is then 1. Finished runs are journalled next to the
    output (OUT.journal/): after Ctrl-C or a crash, --resume runs only the missing ones.
    """
    from gsh_lab.errors import WriteError, one_line
    from gsh_lab.sweep.execute import SweepInterrupted, journal_dir, run_sweep
    from gsh_lab.sweep.spec import load_sweep

    if sum(x is not None for x in (jobs, scheduler, dask_local)) > 1:
        fail_input("give only one of -j/--jobs, --scheduler and --dask-local")
    for name, value in (("-j/--jobs", jobs), ("--dask-local", dask_local), ("--chunk", chunk)):
        if value is not None and value < 1:
            fail_input(f"{name} must be at least 1, got {value}")
    if seed is not None and seed < 0:
        fail_input(f"--seed must be a non-negative integer, got {seed}")
    # before anything is read or started (an existing output may be finished: run_sweep)
    check_output_path(output, True)
    if output.exists() and not (overwrite or resume or journal_dir(output).exists()):
        fail_input(f"{output}: output exists; pass --overwrite to replace it")
    spec = load_sweep(sweep_file, seed=seed)
    client = cluster = None
    bar = None if quiet else SweepProgress(f"{spec.name}: {spec.n_runs} runs ({spec.design} over "
                                      f"{', '.join(spec.keys)}) of {spec.protocol_path.name}")
    try:
        if scheduler is not None or dask_local is not None:
            client, cluster = _client(scheduler, dask_local)
        report = run_sweep(spec, output, workers=jobs, client=client, resume=resume,
                           overwrite=overwrite, progress=bar, chunk_size=chunk,
                           command=" ".join(["gsh-lab", *sys.argv[1:]]),
                           warn=lambda m: click.echo(f"warning: {m}", err=True))
    except WriteError as exc:  # (a full disk): one line, the journal keeps what finished
        kept = journal_dir(output)
        click.echo(one_line(f"error: {exc}" + (f"; the finished runs are kept in {kept.name}: "
                                               "run the same command with --resume once there "
                                               "is room" if (kept / "manifest.json").exists()
                                               else "")), err=True)
        sys.exit(EXIT_BREAKDOWN)
    except (KeyboardInterrupt, SweepInterrupted) as exc:
        if bar:
            bar.show(final=True)
        why = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"stopped: {exc}"
        click.echo(f"sweep {why}; the finished runs are kept in {journal_dir(output)}; "
                   "run the same command with --resume to finish", err=True)
        sys.exit(EXIT_INTERRUPTED if isinstance(exc, KeyboardInterrupt) else EXIT_BREAKDOWN)
    finally:
        for c in (client, cluster):
            if c is not None:
                c.close()
    if bar:
        bar.show(final=True)
    counts = ", ".join(f"{n} {s}" for s, n in sorted(report.counts.items()))
    if report.note:
        click.echo(f"{output}: {report.note}", err=True)
    if not quiet and report.written:
        extra = f", {report.resumed} from the journal" if report.resumed else ""
        click.echo(f"wrote {output}: {report.n_runs} runs ({counts}{extra}) in "
                   f"{report.wall_time:.1f} s", err=True)
    if not report.ok:
        if quiet:
            click.echo(f"{output}: {counts}", err=True)
        _say_why(output, report.n_runs)
        sys.exit(EXIT_BREAKDOWN)


def _say_why(output: Path, n_runs: int) -> None:
    """How many runs were not ok and why, grouped by reason (from the file's /summary)."""
    from gsh_lab.result.summary import Summary, failure_lines

    try:
        lines = failure_lines(Summary.read(output).failures(), n_runs, top=5)
    except (OSError, KeyError, ValueError) as exc:  # the file is written: only the report
        lines = [f"(the reasons could not be read back from {output}: {exc})"]
    for line in lines:
        click.echo(line, err=True)
    click.echo(f"(gsh-lab summary {output} prints the table)", err=True)
