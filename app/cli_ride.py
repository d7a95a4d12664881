"""``mountopt ride SCENARIO.json [--out DIR]``: run a ride scenario (models/ride).

Prints the weighted-r.m.s. table of every case side by side (quarter-car scenarios: the
first-mode peaks).  With ``--out DIR`` writes ``result.json`` and, per case, the time
histories and PSDs as CSV.  Bad input: exit code 2, one ``path: reason`` line per error.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from pathlib import Path

from .cli_common import CliError, Parser, output_dir, read_json_input, run_command


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "ride",
        help="run a ride-comfort scenario",
        description="Run a ride-comfort scenario (mountopt.ride/1): the 10-DOF full vehicle "
        "of seeds 001/002 or the seed 000 quarter car. Prints the weighted r.m.s. "
        "of every case (quarter car: the first-mode peaks); --out DIR also writes "
        "result.json and the time histories and PSDs as CSV.",
    )
    p.add_argument("scenario", help="scenario JSON file (format mountopt.ride/1)")
    p.add_argument("--out", metavar="DIR", help="write result.json and CSV series here")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_ride)
    return p


def _say(message: str) -> None:
    print(f"ride: {message}", file=sys.stderr, flush=True)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "case"


def _write_csv(path: Path, block: dict) -> None:
    keys = [k for k, v in block.items() if isinstance(v, list)]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        w.writerows(zip(*(block[k] for k in keys)))


def write_outputs(result: dict, out: Path) -> list[Path]:
    from models.ride.results import json_safe

    out.mkdir(parents=True, exist_ok=True)
    written = [out / "result.json"]
    written[0].write_text(json.dumps(json_safe(result), indent=1), encoding="utf-8")
    for i, c in enumerate(result.get("cases", [])):
        stem = f"{i:02d}_{_slug(c.get('name', 'case'))}"
        if result.get("model") == "quarter_car":
            block = {"omega_rad_s": result["omega_rad_s"]}
            for r in c["by_amplitude"]:
                block[f"x_s_max_m_alpha_{r['amplitude_m']:g}"] = r["x_s_max_m"]
            written.append(out / f"{stem}_max_chassis_displacement.csv")
            _write_csv(written[-1], block)
            continue
        for key, suffix in (("time", "time.csv"), ("psd", "psd.csv")):
            if key in c:
                written.append(out / f"{stem}_{suffix}")
                _write_csv(written[-1], c[key])
    return written


def cmd_ride(args: argparse.Namespace) -> int:
    from models.ride.results import table_text
    from models.ride.scenario import ScenarioError, run_scenario

    path = args.scenario
    sc = read_json_input(path)  # the size cap and the messages of every loader
    out = output_dir("--out", args.out) if args.out is not None else None  # before the simulation, not after it
    if args.out is not None and isinstance(sc, dict):
        # time histories and PSDs are only worth writing when asked for
        outs = sc.get("outputs") if isinstance(sc.get("outputs"), dict) else {}
        sc["outputs"] = {**outs, "psd": True, "time_histories": True}
    try:
        result = run_scenario(sc, progress=None if args.quiet else _say)
    except ScenarioError as exc:
        raise CliError([f"{path}: {e}" for e in exc.errors]) from None
    except (ValueError, KeyError, TypeError) as exc:
        raise CliError([f"{path}: {exc}"]) from None
    sys.stdout.write(f"{result.get('name', '')}\n")
    sys.stdout.write(table_text(result))
    if out is not None:
        try:
            files = write_outputs(result, out)
        except OSError as exc:
            raise CliError([f"{args.out}: cannot write: {exc}"]) from None
        sys.stdout.write(f"wrote {len(files)} files to {args.out}\n")
    return 0


def main(argv=None) -> int:
    parser = Parser(prog="mountopt")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
