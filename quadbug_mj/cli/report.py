"""``quadbug report DIR [DIR ...]``: summary.md, the plots and runs.parquet of a
campaign drawn again from its runs.csv alone; several folders report as one
campaign (merged by run_id), written with their merged runs.csv into ``--out``.

Exit status: 0 written, 2 a folder without a sweep's runs.csv, folders of different
campaigns (other swept options), an unwritable or busy --out (nothing written).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from quadbug_mj.cli.common import UsageError, ensure_writable_dir, usage

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    rp = sub.add_parser("report", help="draw a campaign's summary.md and plots again from its runs.csv",
                        description="Read runs.csv from each campaign folder and write summary.md, the plots "
                                    "and runs.parquet (with pyarrow) from those rows alone: the same "
                                    "figures 'quadbug sweep' writes. Several folders (a campaign split over "
                                    "machines or seed ranges) are merged by run_id into one report, with "
                                    "the merged runs.csv, in --out.")
    rp.add_argument("folders", nargs="+", metavar="DIR", help="campaign folders ('quadbug sweep --out')")
    rp.add_argument("--out", metavar="DIR",
                    help="where to write (default: the folder itself when one is given; needed for several)")
    rp.set_defaults(func=run, no_video=True)
    return rp


def run(args) -> int:
    from quadbug_mj.campaigns.execute import campaign_folder
    from quadbug_mj.campaigns.store import CsvStore, merge_runs
    from quadbug_mj.campaigns.summary import write_report

    folders = [Path(f) for f in args.folders]
    if len(folders) > 1 and not args.out:
        raise UsageError(f"{len(folders)} folders are merged into one report: give the folder to write it "
                         "to with --out DIR")
    try:
        columns, rows, notes = merge_runs(folders)
    except ValueError as exc:
        raise usage(exc) from exc
    out = Path(args.out) if args.out else folders[0]
    ensure_writable_dir(out)
    same = len(folders) == 1 and out.resolve() == folders[0].resolve()
    if not same and (out / "runs.csv").exists():
        from quadbug_mj.campaigns.store import read_runs
        try:
            if not {r["run_id"] for r in read_runs(out)[1]} <= {r["run_id"] for r in rows}:
                raise UsageError(f"--out {out} holds rows of another campaign in its runs.csv (flights "
                                 "none of the folders has); give an empty folder, or one of the folders, with --out")
        except ValueError as exc:
            raise usage(exc) from exc
    for text in notes:
        print(f"quadbug report: notice: {text}", file=sys.stderr)
    try:
        with campaign_folder(out):  # not while a sweep writes there
            if not same:
                tmp = out / ".runs.csv.merging"
                tmp.unlink(missing_ok=True)
                with CsvStore(tmp, columns, key="run_id") as store:
                    store.extend(rows)
                os.replace(tmp, out / "runs.csv")
            written = write_report(rows, columns, out)
    except ValueError as exc:
        raise usage(exc) from exc
    n_reached = sum(r["outcome"] == "reached" for r in rows)
    print(f"report: {len(rows)} flights from {len(folders)} folder{'s' if len(folders) > 1 else ''} "
          f"({n_reached} reached); wrote {out}{os.sep}: " + ", ".join(([] if same else ["runs.csv"]) + written))
    return 0
