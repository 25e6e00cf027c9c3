"""The `padl` command line. Thin: parse, call a module, print.

Every command that prints results takes --json and then prints only JSON on
stdout; progress goes to stderr. User mistakes end with one line
`padl: error: ...` on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from padl.errors import PadlError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise PadlError(message)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def _emit(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")


def _cmd_character_info(args: argparse.Namespace) -> None:
    from padl.character.layout import BODY_NAMES, hinge_names, load_character_model, mjcf_path

    model = load_character_model()
    _emit(
        {
            "nq": int(model.nq),
            "nv": int(model.nv),
            "nu": int(model.nu),
            "bodies": list(BODY_NAMES),
            "joints": list(hinge_names()),
            "mjcf": str(mjcf_path()),
        },
        args.json,
    )


def _cmd_bench_sim(args: argparse.Namespace) -> None:
    import torch

    from padl.bench import bench_sim

    # the simulator's own threads use every core; torch's would only compete with them
    torch.set_num_threads(1)
    _emit(bench_sim(args.num_envs, args.seconds, threads=args.threads, seed=args.seed), args.json)


def _cmd_render(args: argparse.Namespace) -> None:
    import torch

    from padl.viz.render import RenderConfig
    from padl.viz.standing import render_standing

    torch.set_num_threads(1)
    result = render_standing(Path(args.out), args.seconds, RenderConfig(width=args.width, height=args.height))
    _emit(result, args.json)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="padl", description="Language-directed physics-based character animation (PADL).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    character = sub.add_parser("character", help="the sword-and-shield humanoid")
    character_sub = character.add_subparsers(dest="character_command", required=True, parser_class=_Parser)
    info = character_sub.add_parser("info", help="model sizes, body and joint names")
    info.add_argument("--json", action="store_true", help="print JSON only")
    info.set_defaults(func=_cmd_character_info)

    bench = sub.add_parser("bench", help="throughput measurements")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True, parser_class=_Parser)
    sim = bench_sub.add_parser("sim", help="physics vs full environment step, samples/s")
    sim.add_argument("--num-envs", type=_positive_int, default=64)
    sim.add_argument("--seconds", type=_positive_float, default=10.0, help="timed seconds of each of the two measurements")
    sim.add_argument("--threads", type=int, default=0, help="simulation threads (0: one per core)")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--json", action="store_true", help="print JSON only")
    sim.set_defaults(func=_cmd_bench_sim)

    render = sub.add_parser("render", help="video of the character standing under PD control")
    render.add_argument("--out", default="standing.mp4", help="output video (.mp4 or .gif)")
    render.add_argument("--seconds", type=_positive_float, default=3.0)
    render.add_argument("--width", type=_positive_int, default=480)
    render.add_argument("--height", type=_positive_int, default=272)
    render.add_argument("--json", action="store_true", help="print JSON only")
    render.set_defaults(func=_cmd_render)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except PadlError as exc:
        print(f"padl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("padl: error: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"padl: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
