"""`python -m irl_trainer.report <run dir> [...] [--out DIR]`: regenerate the report."""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments, build the report, print where it is; exit 2 on bad input."""
    from .build import build_report
    from .runs import ReportError

    ap = argparse.ArgumentParser(prog="python -m irl_trainer.report",
                                 description="Build report.md/report.html and figures from IRL runs.")
    ap.add_argument("runs", type=Path, nargs="+",
                    help="run directories (with metrics.json) or a `swarm-irl reproduce` output root")
    ap.add_argument("--out", type=Path, default=None,
                    help="output directory (default: <first run dir>/report)")
    ap.add_argument("--heat-bins", type=int, default=20, help="cells per heat-map axis (default 20)")
    ap.add_argument("--trace-episodes", type=int, default=3, help="episodes in Fig. 4/7 (default 3)")
    ap.add_argument("--robot", type=int, default=0, help="robot index of Fig. 4/7 (default 0)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    out = args.out if args.out is not None else args.runs[0] / "report"
    try:
        path = build_report(args.runs, out, heat_bins=args.heat_bins,
                            trace_episodes=args.trace_episodes, trace_robot=args.robot)
    except (ReportError, FileNotFoundError, ValueError) as exc:
        print(f"irl_trainer.report: {exc}", file=sys.stderr)
        return 2
    print(f"report: {path} (and {path.with_suffix('.html')})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
