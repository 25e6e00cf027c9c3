"""The `padl` argument parser: one subparser per command, shared flags from parent parsers."""

from __future__ import annotations

import argparse

from padl.cli import commands as c
from padl.errors import PadlError
from padl.sim import BACKENDS


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, no usage dump
        raise PadlError(message)


class _Help(argparse.HelpFormatter):
    """Every flag's help ends with its default, unless it states it already or has none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        empty = default is None or default is False or default == [] or default == argparse.SUPPRESS
        if "default" in text or empty or not action.option_strings:
            return text
        return f"{text} (default: {default})"


def _caption_rollout_args(p: argparse.ArgumentParser, dataset_help: str, features_help: str) -> None:
    """The flags of a skill policy rolled out once per caption (eval coverage, eval skills)."""
    p.add_argument("--episodes-per-caption", type=_whole(1, 64), default=1,
                   help="trajectories per caption: the mean action, then sampled actions (default 1)")
    p.add_argument("--dataset", help=dataset_help)
    p.add_argument("--seed", type=_seed, default=0, help="seed of the sampled actions (default 0)")
    p.add_argument("--control-steps", type=_whole(1, 3000), default=300, help="steps per trajectory (default 300: 10 s)")
    p.add_argument("--features", choices=["pose", "discriminator"], default="pose", help=features_help)


def _whole(low: int, high: int):
    """An argparse type: a whole number in [low, high] (bounded, so no flag can ask for unbounded memory)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number in [{low}, {high}], got {value}")
        return value

    return parse


_positive_int = _whole(1, 2**62)
_seed = _whole(0, 2**63 - 1)
_num_envs = _whole(1, 16384)  # environments of one process (the CPU simulator holds one MjData each)
_threads = _whole(0, 4096)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 < value <= 1e7:  # NaN and inf fail too
        raise argparse.ArgumentTypeError(f"expected a positive number up to 1e7, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 <= value <= 1e7:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1e7], got {text}")
    return value


class _Shared:
    """The flags several commands take, as parent parsers: one definition each."""

    def __init__(self):
        self.json_ = _flag("--json", action="store_true", help="print JSON only")
        self.emb = _flag("--embedding", help="skill embedding checkpoint (default: the shipped one)")
        self.pol = _flag(
            "--policies", help="folder with skill/, facing/, location/, strike/ policies (default: the shipped ones)"
        )
        self.size = _flag("--width", type=_positive_int, default=480, help="video width (pixels)")
        self.size.add_argument("--height", type=_positive_int, default=272, help="video height (pixels)")
        self.dev = _flag("--device", default="cpu", help="where the networks run: cpu (default), cuda or cuda:N")
        self.thr = _flag("--threads", type=_threads, default=0, help="simulation threads (default 0: one per core)")
        self.phys = _flag("--backend", choices=list(BACKENDS), default="mujoco_cpu",
                          help="physics: mujoco_cpu (C MuJoCo on CPU threads), mjx (MJX's JAX implementation on JAX's "
                               "device) or mjx:warp (MJX's Warp implementation; needs the warp extra)")


def _flag(*names, **kwargs) -> argparse.ArgumentParser:
    parent = _Parser(add_help=False)
    parent.add_argument(*names, **kwargs)
    return parent


def build_parser() -> argparse.ArgumentParser:
    shared = _Shared()
    parser = _Parser(prog="padl", description="Language-directed physics-based character animation (PADL).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    character = sub.add_parser("character", help="the sword-and-shield humanoid")
    character_sub = character.add_subparsers(dest="character_command", required=True, parser_class=_Parser)
    info = character_sub.add_parser("info", parents=[shared.json_], help="model sizes, body and joint names")
    info.set_defaults(func=c._cmd_character_info)

    bench = sub.add_parser("bench", help="throughput measurements")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True, parser_class=_Parser)
    sim = bench_sub.add_parser("sim", parents=[shared.json_, shared.thr, shared.phys],
                             help="physics vs full environment step, samples/s")
    sim.add_argument("--num-envs", type=_num_envs, default=64, help="parallel environments")
    sim.add_argument("--seconds", type=_positive_float, default=10.0, help="timed seconds of each of the three measurements")
    sim.add_argument("--seed", type=_seed, default=0, help="seed of the random actions")
    sim.set_defaults(func=c._cmd_bench_sim)
    bt = bench_sub.add_parser(
        "train", parents=[shared.json_, shared.thr, shared.dev, shared.phys],
        help="end-to-end training samples/s, where the time goes, and its ratio to the environment step"
    )
    bt.add_argument("--recipe", help="train with this recipe's settings from its documented start (default: a fresh "
                    "skill-task run at the defaults)")
    bt.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override after the recipe")
    bt.add_argument("--sim-seconds", type=_non_negative_float, default=5.0,
                    help="seconds of each `bench sim` measurement at the same environment count (0: skip)")
    bt.add_argument("--num-envs", type=_num_envs, default=None, help="parallel environments (default: the recipe's, or 64)")
    bt.add_argument("--samples", type=_positive_int, default=65536, help="control samples to train (default 65536)")
    bt.add_argument("--preset", choices=["cpu", "paper"], default="cpu", help="network sizes (default cpu)")
    bt.add_argument("--seed", type=_seed, default=0, help="seed of the run")
    bt.set_defaults(func=c._cmd_bench_train)

    render = sub.add_parser(
        "render", parents=[shared.json_, shared.size], help="video of the character standing under PD control"
    )
    render.add_argument("--out", default="standing.mp4", help="output video (.mp4 or .gif)")
    render.add_argument("--seconds", type=_positive_float, default=3.0, help="simulated seconds")
    render.set_defaults(func=c._cmd_render)

    data = sub.add_parser("data", help="motion clips and captioned datasets")
    data_sub = data.add_subparsers(dest="data_command", required=True, parser_class=_Parser)
    imp = data_sub.add_parser("import", parents=[shared.json_], help="convert mocap files into clips and a dataset.yaml")
    imp.add_argument("sources", nargs="+", metavar="SRC", help="mocap files (DeepMimic .txt, ASE .npy)")
    imp.add_argument("--format", required=True, choices=["deepmimic", "ase"], help="the files' format")
    imp.add_argument("--out", required=True, help="dataset folder (created, or merged into)")
    imp.add_argument("--captions", help="YAML mapping clip ids to lists of captions")
    imp.set_defaults(func=c._cmd_data_import)
    info_d = data_sub.add_parser("info", parents=[shared.json_], help="validate a dataset and list its clips")
    info_d.add_argument("dataset", nargs="?", help="dataset folder (default: the built-in dataset)")
    info_d.set_defaults(func=c._cmd_data_info)

    rm = sub.add_parser(
        "render-motion", parents=[shared.json_, shared.size], help="play a clip kinematically to a video and/or a filmstrip"
    )
    rm.add_argument("clip", help="clip id")
    rm.add_argument("--out", help="output video (.mp4 or .gif)")
    rm.add_argument("--filmstrip", help="also write 6 evenly spaced frames side by side (.png)")
    rm.add_argument("--dataset", help="dataset folder (default: the built-in dataset)")
    rm.add_argument("--variant", help="show one of the clip's variants instead: mirror or turn:RATE (e.g. turn:+15)")
    rm.set_defaults(func=c._cmd_render_motion)

    embed = sub.add_parser("embed", help="skill embedding: motions and language in one space")
    embed_sub = embed.add_subparsers(dest="embed_command", required=True, parser_class=_Parser)
    tr = embed_sub.add_parser("train", parents=[shared.json_], help="train the motion autoencoder and text head")
    tr.add_argument("--dataset", help="dataset folder (default: the built-in dataset)")
    tr.add_argument("--out", required=True, help="run folder (checkpoint)")
    tr.add_argument("--steps", type=_positive_int, help="total optimisation steps (default 2500)")
    tr.add_argument("--seed", type=_seed, default=0, help="seed of the networks and batches")
    tr.add_argument("--text-encoder", default="minilm", help="minilm, st:/path or clip:/path")
    tr.add_argument("--resume", action="store_true", help="continue the run in --out")
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override an EmbeddingConfig field")
    tr.set_defaults(func=c._cmd_embed_train)
    for name, func, helptext in (
        ("query", c._cmd_embed_query, "rank clips for skill commands read from stdin"),
        ("encode", c._cmd_embed_encode, "skill latent of one text"),
        ("eval", c._cmd_embed_eval, "caption retrieval and reconstruction"),
    ):
        p = embed_sub.add_parser(name, parents=[shared.json_], help=helptext)
        p.add_argument("--checkpoint", help="embedding checkpoint (default: the shipped one)")
        p.set_defaults(func=func)
        if name == "query":
            p.add_argument("--top", type=_positive_int, help="only the K best clips")
        if name == "encode":
            p.add_argument("text", help="a skill command")
        if name == "eval":
            p.add_argument("--dataset", help="dataset folder (default: the checkpoint's)")
            p.add_argument("--captions", help="YAML of clip id -> captions to evaluate instead (e.g. paraphrases)")
    bl = embed_sub.add_parser("baseline", parents=[shared.json_], help="raw or PCA text-latent baseline checkpoint")
    bl.add_argument("--kind", required=True, choices=["raw", "pca"], help="raw text latents or their PCA to 128-D")
    bl.add_argument("--dataset", help="dataset folder (default: the built-in dataset)")
    bl.add_argument("--out", required=True, help="checkpoint folder to write")
    bl.add_argument("--text-encoder", default="minilm", help="minilm, st:/path or clip:/path")
    bl.set_defaults(func=c._cmd_embed_baseline)
    st = embed_sub.add_parser("store", parents=[shared.json_],
                              help="keep the text encoder's outputs for the captions and standard skill commands "
                                   "beside a checkpoint, so those need no text encoder")
    st.add_argument("--checkpoint", help="embedding checkpoint (default: the shipped one)")
    st.add_argument("--dataset", help="dataset folder (default: the checkpoint's)")
    st.add_argument("--text", action="append", default=[], metavar="TEXT", help="another text to keep (repeatable)")
    st.set_defaults(func=c._cmd_embed_store)

    train = sub.add_parser(
        "train", parents=[shared.json_, shared.emb, shared.dev, shared.phys],
        help="train a policy with PPO and the joint skill discriminator"
    )
    train.add_argument("--recipe", help="a shipped recipe (skill, facing, location, strike, paper) or a recipe .yaml file")
    train.add_argument(
        "--task", choices=["skill", "facing", "location", "strike"], help="the task (default: the recipe's, else skill)"
    )
    train.add_argument("--out", help="run folder")
    train.add_argument("--dataset", help="dataset folder (default: the built-in dataset)")
    train.add_argument("--samples", type=_positive_int, help="total control samples (default: the recipe's, else 1000000)")
    train.add_argument("--num-envs", type=_num_envs, help="parallel environments (default: the recipe's, else 64)")
    train.add_argument("--preset", choices=["cpu", "paper"], help="network sizes and rules before the recipe (default: cpu)")
    train.add_argument("--init", help="warm-start the networks from another run (e.g. the skill policy)")
    train.add_argument("--resume", action="store_true", help="continue the run in --out up to --samples")
    train.add_argument("--seed", type=_seed, help="seed of networks, goals and starts (default: the recipe's, else 0)")
    train.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key after the recipe (the keys: --show-config)",
    )
    train.add_argument("--show-config", action="store_true", help="print the resolved config as YAML and exit")
    train.set_defaults(func=c._cmd_train)

    ex = sub.add_parser(
        "export", parents=[shared.json_], help="a slim copy of a policy run: only what acting needs (policy and normaliser)"
    )
    ex.add_argument("run", metavar="RUN_DIR", help="a run, snapshot or average")
    ex.add_argument("--out", required=True, help="checkpoint folder to write (must not hold one)")
    ex.add_argument("--with-critics", action="store_true",
                    help="also keep the value network and the discriminator (about 1.2 MB), so that "
                         "`padl train --init` goes on with them instead of starting them fresh")
    ex.add_argument("--mirror", choices=("off", "left", "right"),
                    help="the export acts through the character's mirror for targets on this side "
                         "(its config's mirror.side; default: the run's)")
    ex.set_defaults(func=c._cmd_export)

    av = sub.add_parser(
        "average", parents=[shared.json_], help="average the policy weights of a run's snapshots into one checkpoint"
    )
    av.add_argument("runs", nargs="+", metavar="RUN_DIR", help="runs or snapshots of one training lineage")
    av.add_argument("--out", required=True, help="checkpoint folder to write (must not hold one)")
    av.set_defaults(func=c._cmd_average)

    ev = sub.add_parser("eval", help="evaluate trained models")
    ev_sub = ev.add_subparsers(dest="eval_command", required=True, parser_class=_Parser)
    et = ev_sub.add_parser(
        "task",
        parents=[shared.json_, shared.emb, shared.thr, shared.dev, shared.phys],
        help="success, return, episode length and falls of a policy under stated conditions",
    )
    et.add_argument(
        "--checkpoint", required=True, help="a run, snapshot, average or slim export (e.g. padl/data/checkpoints/policies/strike)"
    )
    et.add_argument("--episodes", type=_positive_int, default=32, help="episodes to run (default 32)")
    et.add_argument("--seed", type=_seed, default=0, help="seed of the starts and goals (default 0)")
    et.add_argument(
        "--start",
        choices=["standing", "reference"],
        help="episodes start standing or from a reference state of their clip (default: as trained)",
    )
    et.add_argument("--skill-text", help="condition every episode on this skill command's latent (default: the clips' own z)")
    et.add_argument(
        "--clip", action="append", metavar="ID", help="episodes play only this clip (repeatable; default: all, by weight)"
    )
    et.add_argument(
        "--distance",
        nargs=2,
        type=float,
        metavar=("MIN", "MAX"),
        help="block distance range in m, location and strike (default: as trained)",
    )
    et.add_argument(
        "--goal", action="append", metavar="KEY=VALUE", help="override a goal setting (repeatable), e.g. facing_point_prob=1"
    )
    et.add_argument(
        "--mirror", choices=("off", "left", "right"),
        help="act through the character's mirror for targets on this side (default: as the checkpoint says)",
    )
    et.add_argument("--dataset", help="dataset folder (default: the built-in dataset)")
    et.set_defaults(func=c._cmd_eval_task)

    cov = ev_sub.add_parser(
        "coverage", parents=[shared.json_, shared.emb, shared.dev, shared.phys],
        help="dataset coverage of a skill policy prompted with every clip's captions (the paper's measure)",
    )
    cov.add_argument("--checkpoint", help="a skill-policy run or export (e.g. padl/data/checkpoints/policies/skill)")
    cov.add_argument("--compare", nargs="+", metavar="DIR", help="several skill policies, one curve each, in one figure")
    cov.add_argument("--embeddings", nargs="+", metavar="EMB",
                     help="with --compare: each policy's skill space, in order ('-' = the shipped one)")
    cov.add_argument("--labels", nargs="+", metavar="NAME", help="with --compare: the legend's names (default: folder names)")
    _caption_rollout_args(cov, "dataset folder (default: the built-in dataset)",
                          "pose: mean per-point position error in m, eps in [0, 0.4]; discriminator: the normalised "
                          "140 features the discriminator sees, eps in [0, 3] (default pose)")
    cov.add_argument("--plot", help="write the curve(s) to this .png")
    cov.set_defaults(func=c._cmd_eval_coverage)

    sk = ev_sub.add_parser(
        "skills", parents=[shared.json_, shared.emb, shared.dev, shared.phys],
        help="the skill policy prompted with each caption: the clip its trajectory covers best, confusion, top-1, falls",
    )
    sk.add_argument("--checkpoint", required=True,
                    help="a skill-policy run or export (e.g. padl/data/checkpoints/policies/skill)")
    _caption_rollout_args(sk, "dataset folder with the skill space's clips (default: the built-in dataset)",
                          "the coverage's feature space, as in eval coverage (default pose)")
    sk.add_argument("--plot", help="write the confusion heat map to this .png")
    sk.set_defaults(func=c._cmd_eval_skills)

    ip = ev_sub.add_parser(
        "interpolate", parents=[shared.json_, shared.emb, shared.dev, shared.phys],
        help="a skill policy under slerp(z_from, z_to, t): forward speed, pelvis height and falls per t",
    )
    ip.add_argument("--checkpoint", required=True, help="a skill-policy run or export")
    ip.add_argument("--from", dest="text_from", required=True, help="the skill command at t = 0")
    ip.add_argument("--to", dest="text_to", required=True, help="the skill command at t = 1")
    ip.add_argument("--steps", type=_whole(2, 33), default=5, help="values of t from 0 to 1 (default 5)")
    ip.add_argument("--episodes", type=_whole(1, 64), default=8, help="episodes per t (default 8)")
    ip.add_argument("--seed", type=_seed, default=0, help="seed of the sampled actions (default 0)")
    ip.add_argument("--control-steps", type=_whole(1, 3000), default=300, help="steps per episode (default 300: 10 s)")
    ip.add_argument("--plot", help="write the curves to this .png")
    ip.set_defaults(func=c._cmd_eval_interpolate)

    ec = ev_sub.add_parser("commands", parents=[shared.json_],
                           help="task and object accuracy of the command parser, with confusion tables")
    ec.add_argument("--file", required=True,
                    help="command<TAB>task<TAB>object[,object] lines (.tsv), or a set of padl/control/data/ (.yaml)")
    ec.add_argument("--objects", help="scene objects, comma-separated (default: the YAML set's)")
    ec.add_argument("--parser", default="minilm", help="command parser backend (default minilm)")
    ec.set_defaults(func=c._cmd_eval_commands)

    rp = sub.add_parser("report", parents=[shared.json_, shared.dev],
                        help="measure the shipped checkpoints and write DIR/index.html and DIR/report.md")
    rp.add_argument("--out", required=True, help="folder to write the report into")
    rp.add_argument("--policies", help="folder with skill/, facing/, location/, strike/ (default: the shipped ones)")
    rp.add_argument("--compare", nargs="+", metavar="DIR", help="skill policies for the coverage comparison")
    rp.add_argument("--embeddings", nargs="+", metavar="EMB", help="their skill spaces, in order ('-' = the shipped one)")
    rp.add_argument("--labels", nargs="+", metavar="NAME", help="their names in the figure")
    rp.add_argument("--episodes", type=_whole(1, 256), default=32, help="episodes per task evaluation (default 32)")
    rp.set_defaults(func=c._cmd_report)

    command = sub.add_parser("command", help="language commands")
    command_sub = command.add_subparsers(dest="command_command", required=True, parser_class=_Parser)
    cp = command_sub.add_parser("parse", help="task commands on stdin (one per line) -> task, object and skill")
    cp.add_argument("--objects", required=True, help="the scene's objects by colour, e.g. red,green,blue")
    cp.add_argument("--parser", default="minilm", help="minilm (default, offline) or hf-mc:/path/to/model")
    cp.add_argument("--json", action="store_true", help="one JSON object per line")
    cp.set_defaults(func=c._cmd_command_parse)

    pl = sub.add_parser(
        "play",
        parents=[shared.json_, shared.emb, shared.pol, shared.dev, shared.phys],
        help="direct the character with a task and a skill command, on video",
    )
    pl.add_argument("--task-command", help='e.g. "knock over the blue block" (none: the skill command alone)')
    pl.add_argument("--skill-command", help='e.g. "shield charge forward" (default with a task: walk forward)')
    pl.add_argument("--script", help="YAML list of commands {at, task, skill, blend, limit} (docs/control.md)")
    pl.add_argument("--seconds", type=_positive_float, help="simulated seconds (default 10, or as long as the script can run)")
    pl.add_argument("--seed", type=_seed, default=0, help="seed of the blocks' placement (default 0); with --scene, "
                    "of the character's start: 0 as the file says, any other moved up to 0.3 m and turned up to 20 degrees")
    pl.add_argument("--out", help="video file (.mp4 or .gif; default: no video, only the JSON summary)")
    pl.add_argument("--parser", default="minilm", help="command parser backend (default minilm)")
    pl.add_argument("--no-captions", action="store_true", help="do not draw the commands on the video")
    pl.add_argument("--scene", help="a scene file (YAML: blocks and the character's start; docs/control.md; "
                    "default: five blocks on a ring turned by --seed)")
    pl.add_argument("--no-routing", action="store_true", help="go straight at the target even past other blocks")
    pl.set_defaults(func=c._cmd_play)

    sv = sub.add_parser("serve", parents=[shared.pol, shared.dev, shared.phys],
                        help="live web viewer: type commands, watch the character")
    sv.add_argument("--host", default="127.0.0.1", help="bind address (default: localhost only)")
    sv.add_argument("--port", type=int, default=8080, help="port")
    sv.add_argument("--parser", default="minilm", help="command parser backend")
    sv.add_argument("--scene", help="a scene file (YAML: blocks and the character's start; docs/control.md)")
    sv.add_argument("--no-routing", action="store_true", help="go straight at the target even past other blocks")
    sv.set_defaults(func=c._cmd_serve)
    return parser
