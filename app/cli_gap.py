"""``mountopt gap`` and ``mountopt synth-measurement`` (the model-gap workflow, docs/model-gap.md).

``register(subparsers)`` adds both commands to the ``mountopt`` parser (app/cli.py calls it);
``python -m app.cli_gap ...`` runs them alone. Bad input exits with code 2 and one line per
error, ``mountopt: path: reason``; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .cli_common import CliError, in_file, non_negative_int, output_dir, output_file, read_json_input


def cmd_gap(args: argparse.Namespace) -> int:
    from solver.gap.measurement import MeasurementFileError, load_measurement_file
    from solver.gap.report import write_outputs
    from solver.gap.workflow import run_gap

    try:
        measurement = load_measurement_file(args.measurement)
    except MeasurementFileError as exc:
        raise CliError(in_file(args.measurement, exc.errors)) from None
    except RecursionError:  # in case the loader does not catch it itself
        raise CliError([f"{args.measurement}: invalid JSON: nested too deeply"]) from None
    out = output_dir("--out", args.out)  # before the workflow, which takes seconds to minutes
    say = detail = None
    if not args.quiet:
        # On a terminal each candidate overwrites one status line; in a log, the stages only.
        tty = sys.stderr.isatty()

        def say(msg: str) -> None:
            print(f"\r\033[Kgap: {msg}" if tty else f"gap: {msg}", file=sys.stderr)

        if tty:

            def detail(msg: str) -> None:
                print(f"\r\033[Kgap: {msg}"[:120], end="", file=sys.stderr, flush=True)

    report = run_gap(measurement, progress=say, detail=detail)
    if detail is not None:
        print("\r\033[K", end="", file=sys.stderr)
    try:
        paths = write_outputs(report, out)
    except OSError as exc:
        raise CliError([f"--out: could not write ({exc.strerror or exc})"]) from None
    if not args.quiet:
        eff = report["effect"]
        line = f"verdict: {report['verdict']}"
        if eff:
            m = eff["main"]
            what = {"unexplained": "best partial fit: ", "weak": "likeliest, within the noise: "}.get(
                report["verdict"], ""
            )
            line += f" — {what}{eff['label']} ({m['name']} = {m['value']:.4g} ± {m['std']:.2g}, ΔBIC {eff['dbic']:.1f})"
        for extra in report["effects"][1:]:
            line += f" + {extra['label']}"
        rest = report["remaining"] or report["unexplained"]
        if rest:
            w = rest["where"]
            line += f"; structured residuals in {', '.join(w['channels'][:3]) or '-'} ({', '.join(w['bands'][:2]) or '-'}, side {w['side']})"
        if report["ambiguous_with"] and len(report["ambiguous_with"]) > 1:
            line += " — not told apart from " + " / ".join(x["label"] for x in report["ambiguous_with"][1:])
        print(line)
        for d in report["discriminating_measurements"] or []:
            best = d["in_sweep"][0]
            print(
                f"to tell it from {d['rival']}: measure {best['channel']} ({best['separation_sigma']:.0f} σ apart over the sweep)"
            )
        print(
            f"reduced chi2: {report['before']['reduced_chi2']:.4g} -> {report['after']['reduced_chi2']:.4g} "
            f"(noise band {report['after']['consistent_band'][0]:.3f}-{report['after']['consistent_band'][1]:.3f})"
        )
        print(f"wrote {paths['report']}, {paths['system']}, {paths['html']} ({report['elapsed_s']:.1f} s)")
    return 0


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:  # e.g. a JSON text too long to be a file name: it is not a file
        return False


def _effect_arg(text: str | None):
    """--effect: a JSON object, or @FILE (or a FILE name) holding one."""
    if text is None:
        return None
    path = Path(text[1:] if text.startswith("@") else text)
    if text.startswith("@") or (not text.lstrip().startswith("{") and _is_file(path)):
        try:
            effect = read_json_input(str(path))
        except CliError as exc:
            raise CliError([f"--effect: {line}" for line in exc.lines]) from None
    else:
        try:
            effect = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CliError([f"--effect: invalid JSON: {exc.msg} (column {exc.colno})"]) from None
        except RecursionError:
            raise CliError(["--effect: invalid JSON: nested too deeply"]) from None
    if not isinstance(effect, dict) or not isinstance(effect.get("type"), str):
        raise CliError(["--effect.type: field required (a JSON object with a 'type')"])
    return effect


def _effect_failure(exc: Exception, effect: dict | None, system_path: str) -> str:
    """A failure of the simulation as one line: a missing effect field is named (KeyError says only its key)."""
    reason = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
    if effect is None:
        return f"{system_path}: {reason}"
    if isinstance(reason, str) and reason.isidentifier() and reason not in effect:
        return f"--effect.{reason}: field required"
    return f"--effect: {reason}"


MAX_LISTED_CHANNELS = 12


def _check_channel_names(names: list[str], spec, compact: bool) -> None:  # noqa: ANN001
    """--magnitude-only: refuse names that are not channels (a typo would silently write re/im)."""
    from solver.gap.synth import default_channels

    known = [c["name"] for c in default_channels(spec, compact)]
    unknown = [n for n in names if n not in known]
    if unknown:
        shown = ", ".join(known[:MAX_LISTED_CHANNELS]) + (", ..." if len(known) > MAX_LISTED_CHANNELS else "")
        raise CliError([f"--magnitude-only: no channel {n!r} (channels: {shown})" for n in unknown])


def _write(flag: str, path: Path, text: str) -> None:
    try:
        path.write_text(text)
    except OSError as exc:
        raise CliError([f"{flag}: could not write ({exc.strerror or exc})"]) from None


def cmd_synth(args: argparse.Namespace) -> int:
    from models.checks import physical_errors
    from models.effect_specs import EFFECT_TYPES
    from models.system import SystemFileError, parse_system
    from solver.gap.synth import OUT_OF_LIBRARY, RICHER, synthesize

    effect = _effect_arg(args.effect)
    system = read_json_input(args.system)
    try:
        spec = parse_system(system)
    except SystemFileError as exc:
        raise CliError(in_file(args.system, exc.errors)) from None
    errors = physical_errors(spec)  # as evaluate does: an impossible system simulates to NaN
    if errors:
        raise CliError(in_file(args.system, errors))
    if not (args.noise > 0 and args.noise < 10):
        raise CliError([f"--noise: must be > 0 and < 10 (got {args.noise})"])
    _check_channel_names(args.magnitude_only or [], spec, args.compact)
    out = output_file("--out", args.out)  # both checked before anything is simulated or written
    truth = output_file("--truth", args.truth) if args.truth else None
    if effect is not None and effect["type"] not in (*EFFECT_TYPES, *OUT_OF_LIBRARY, *RICHER):
        raise CliError(
            [
                f"--effect.type: unknown effect type {effect['type']!r} (the library's: {', '.join(EFFECT_TYPES)}; "
                f"richer or outside it: {', '.join((*RICHER, *OUT_OF_LIBRARY))})"
            ]
        )
    if effect is not None and effect["type"] not in OUT_OF_LIBRARY and effect["type"] not in RICHER:
        try:
            parse_system(dict(system, effects=list(system.get("effects", [])) + [effect]))
        except SystemFileError as exc:
            n = len(system.get("effects", []))
            prefix = f"effects[{n}]"
            raise CliError(
                [("--effect" + line[len(prefix) :]) if line.startswith(prefix) else line for line in exc.errors]
            ) from None
    try:
        data = synthesize(
            system,
            effect,
            noise=args.noise,
            seed=args.seed,
            compact=args.compact,
            magnitude_only=tuple(args.magnitude_only or ()),
        )
    except (KeyError, ValueError, TypeError) as exc:
        raise CliError([_effect_failure(exc, effect, args.system)]) from None
    try:
        text = json.dumps(data, indent=1, allow_nan=False)  # strict JSON: `mountopt gap` refuses NaN anyway
    except ValueError:
        raise CliError(
            [
                f"{args.system}: the simulated measurement is not finite (NaN or infinity); "
                "check the system's masses, stiffnesses and positions"
            ]
        ) from None
    _write("--out", out, text)
    if truth is not None:
        _write("--truth", truth, json.dumps({"effect": effect, "noise": args.noise, "seed": args.seed}, indent=1))
    print(f"wrote {args.out}: {len(data['channels'])} channels x {len(data['sweep']['rpm'])} rpm")
    return 0


def register(subparsers) -> None:
    """Add ``gap`` and ``synth-measurement`` to the mountopt sub-command parsers."""
    gap = subparsers.add_parser("gap", help="model-gap workflow: localise, name and add the missing effect")
    gap.add_argument("measurement", help="mountopt.measurement/1 JSON file")
    gap.add_argument("--out", required=True, help="output directory (report.json, system-updated.json, report.html)")
    gap.add_argument("--quiet", action="store_true", help="print nothing on success")
    gap.set_defaults(func=cmd_gap)
    syn = subparsers.add_parser("synth-measurement", help="write a synthetic measurement with a hidden effect")
    syn.add_argument("system", help="mountopt.system/1 JSON file of the tested system")
    syn.add_argument(
        "--effect",
        help="hidden effect: JSON object, or @FILE (an effects[] entry, or flexible_body, "
        "tuned_absorber, force_component; see solver/gap/synth.py)",
    )
    syn.add_argument("--noise", type=float, default=0.02, help="relative noise: σ = REL × channel RMS (0.02)")
    syn.add_argument("--seed", type=non_negative_int, default=0, help="random seed, an integer >= 0 (0)")
    syn.add_argument(
        "--compact", action="store_true", help="12-channel set (z at both sides of each mount, one force each)"
    )
    syn.add_argument("--magnitude-only", nargs="*", metavar="CHANNEL", help="channels written as magnitude[] only")
    syn.add_argument("--truth", help="also write the hidden effect to this file (not into the measurement)")
    syn.add_argument("--out", required=True, help="measurement file to write")
    syn.set_defaults(func=cmd_synth)
