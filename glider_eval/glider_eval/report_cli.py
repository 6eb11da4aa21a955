"""Command line of bringup_scripts/report.sh: a self-contained HTML report of a run or a sweep.

    report.sh PATH [--out DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

PROG = "report.sh"
ALLOWED = "PATH, --out DIR, --json, --help"
EPILOG = """\
PATH is one of
  a bag directory          metadata.yaml + .mcap, as run_mission.sh writes it (RUN/bag)
  a run record directory   record.json + record.npz (run_inprocess.sh, a sweep's runs/<id>)
  a results directory      results.csv (+ tuned.yaml, summary.csv, runs/) of the sweep engine
The report directory (default: PATH_report beside PATH) gets report.html (every figure
embedded as a PNG data URI: open it in a browser, no server needed), figures/*.png and
report.json. It is written into a temporary directory and renamed into place: on any
error nothing is written. An existing --out is replaced only if it holds a report.
Exit status: 0 done; 2 bad argument, PATH not one of the above, or --out refused;
3 the input is damaged (a truncated bag: run `bag.sh repair`; an unreadable record
or results.csv); 1 the report could not be written.
"""


class _Parser(argparse.ArgumentParser):
    def format_usage(self) -> str:
        return super().format_usage().replace("usage:", "Usage:", 1)

    def format_help(self) -> str:
        return super().format_help().replace("usage:", "Usage:", 1)

    def error(self, message: str):
        self.print_usage(sys.stderr)
        sys.stderr.write(f"{self.prog}: error: {message} (allowed: {ALLOWED})\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="A self-contained HTML report (tables, figures, scenario, versions) of a "
                                       "bag, a run record or a sweep's results directory.",
                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("path", metavar="PATH", help="a bag, a run record or a results directory")
    p.add_argument("--out", metavar="DIR", default=None, help="report directory (default: PATH_report beside PATH)")
    p.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    from glider_eval.report import (ReportInputError, build_report, check_out_dir, default_out_dir, detect_input,
                                    write_report)

    start = time.perf_counter()
    try:
        kind = detect_input(args.path)
        out = check_out_dir(args.out if args.out is not None else default_out_dir(args.path))
        html_text, figures, summary = build_report(args.path)
    except ReportInputError as err:
        sys.stderr.write(f"{PROG}: {err}\n")
        return err.exit_code
    try:
        path = write_report(out, html_text, figures, summary)
    except ReportInputError as err:
        sys.stderr.write(f"{PROG}: {err}\n")
        return err.exit_code
    except OSError as err:
        sys.stderr.write(f"{PROG}: cannot write the report to {out}: {err}\n")
        return 1
    wall = time.perf_counter() - start
    print(f"report of the {kind} {args.path}: {path / 'report.html'} ({len(figures)} figures, {wall:.1f} s)")
    if args.json:
        print(json.dumps({"kind": kind, "input": str(args.path), "report": str(path / "report.html"),
                          "figures": sorted(figures), "wall_s": wall}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
