"""``mobo report``: the command line of :mod:`mobo.lab.report`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobo.exceptions import ConfigError, OutputError
from mobo.lab.cyclelog import is_cycle_log
from mobo.lab.report import report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``mobo report``."""
    parser.add_argument("results", metavar="RESULTS",
                        help="results file: JSON list (compare, barn) or JSON lines (sweep), "
                             "or a cycle log (mobo run --log) to replay")
    parser.add_argument("--out", default=None,
                        help="output folder for report.md and the figures, created if "
                             "missing (its parent must exist; default: report for a results "
                             "file; a cycle log without --out prints its summary only)")
    parser.add_argument("--title", default=None, help="report title (default: the file name)")
    parser.add_argument("--data", default=None, help="BARN data file (for the gallery)")


def run(args: argparse.Namespace) -> int:
    """Run ``mobo report``."""
    import matplotlib

    from mobo.lab.files import read_records

    matplotlib.use("Agg")
    path = Path(args.results)
    if not path.is_file():
        raise ConfigError("results", f"no such file: {path}")
    if is_cycle_log(path):
        return _replay(path, args.out)
    out = Path(args.out or "report")
    _check_out(out)
    found = read_records(path)
    note = found.problems(path)
    if note:
        print(f"mobo: warning: {note}", file=sys.stderr)
    records = found.records
    md = report(records, out, args.title or f"Results of {path.name}", args.data)
    print(md.read_text(encoding="utf-8"))
    print(f"wrote {md} and its figures")
    return 0


def _check_out(out: Path) -> None:
    """``--out`` must be a folder (or not exist yet) whose report.md can be written."""
    from mobo.lab.files import check_output

    if out.exists() and not out.is_dir():
        raise OutputError(str(out), "is a file; --out names a folder", "--out")
    check_output(out / "report.md" if out.is_dir() else out, "--out")


def _replay(path: Path, out: str | None) -> int:
    """``mobo report FILE.jsonl`` of a cycle log: the summary, and the figures with --out."""
    from mobo.lab.cyclelog import read_cycle_log
    from mobo.lab.replay import log_summary, replay_report, summary_text

    if out is not None:
        _check_out(Path(out))
    data = read_cycle_log(path)
    note = data.problem_text()
    if note:
        print(f"mobo: warning: {note}", file=sys.stderr)
    print(summary_text(log_summary(data)))
    if out is not None:
        md = replay_report(data, out)
        print(f"wrote {md} and its figures")
    return 0
