"""The `padl` subcommands: each parses nothing, calls one module and prints its result."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from padl.errors import PadlError, print_line
from padl.rl.device import resolve_device


def _path(text: str | None) -> Path | None:
    return Path(text) if text else None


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
    _emit(bench_sim(args.num_envs, args.seconds, threads=args.threads, seed=args.seed, backend=args.backend), args.json)


def _cmd_bench_train(args: argparse.Namespace) -> None:
    from padl.bench import bench_train

    _emit(bench_train(args.num_envs, args.samples, args.device, args.preset, args.threads, args.seed, args.backend,
                      recipe=args.recipe, overrides=args.set, sim_seconds=args.sim_seconds), args.json)


def _cmd_render(args: argparse.Namespace) -> None:
    import torch

    from padl.viz.render import RenderConfig
    from padl.viz.standing import render_standing

    torch.set_num_threads(1)
    result = render_standing(Path(args.out), args.seconds, RenderConfig(width=args.width, height=args.height))
    _emit(result, args.json)


def _cmd_data_import(args: argparse.Namespace) -> None:
    import time

    from padl.motion.importers import import_motions

    start = time.perf_counter()
    dataset = import_motions(
        [Path(p) for p in args.sources], args.format, Path(args.out), Path(args.captions) if args.captions else None
    )
    _emit(
        {"out": str(dataset.root.resolve()), "imported": len(args.sources), "clips": len(dataset.clips),
         "seconds": round(time.perf_counter() - start, 3)},
        args.json,
    )


def _cmd_data_info(args: argparse.Namespace) -> None:
    from padl.motion.dataset import load_dataset

    dataset = load_dataset(Path(args.dataset) if args.dataset else None)
    clips = []
    for entry in dataset.clips:
        clip = dataset.load_clip(entry.id)
        clips.append({"id": entry.id, "frames": clip.num_frames, "fps": clip.fps,
                      "duration_s": round(clip.duration, 4), "captions": entry.captions, "variants": entry.variants})
    result = {"path": str(dataset.root.resolve()), "clips": clips,
              "total_duration_s": round(sum(c["duration_s"] for c in clips), 4),
              "variant_count": sum(len(c["variants"]) for c in clips)}
    if args.json:
        print(json.dumps(result))
    else:
        for c in clips:
            print(f"{c['id']:>18}  {c['frames']:4d} frames @ {c['fps']:g} fps  {c['duration_s']:6.2f} s  {c['captions'][0]}"
                  + (f"  (variants: {', '.join(c['variants'])})" if c["variants"] else ""))
        print(f"{len(clips)} clips and {result['variant_count']} variants, {result['total_duration_s']:.1f} s "
              f"in {result['path']}")


def _cmd_render_motion(args: argparse.Namespace) -> None:
    import torch

    from padl.character.layout import load_character_model
    from padl.motion.dataset import load_dataset
    from padl.viz.motion_video import render_clip_video, render_filmstrip
    from padl.viz.render import RenderConfig, check_video_path

    torch.set_num_threads(1)
    if args.out is None and args.filmstrip is None:
        raise PadlError("give --out VIDEO and/or --filmstrip PNG")
    if args.out:
        check_video_path(Path(args.out))
    if args.filmstrip and not args.filmstrip.lower().endswith(".png"):
        raise PadlError(f"--filmstrip must end in .png, got {Path(args.filmstrip).name!r}")
    dataset = load_dataset(Path(args.dataset) if args.dataset else None)
    clip = dataset.load_clip(args.clip)
    result: dict = {"clip": args.clip}
    if args.variant is not None:
        from padl.motion.variants import make_variant

        declared = dataset.entry(args.clip).variants
        if args.variant not in declared:
            raise PadlError(f"clip {args.clip!r} declares no variant {args.variant!r} "
                            f"(its variants: {', '.join(declared) or 'none'})")
        clip = make_variant(clip, args.variant)
        result["variant"] = args.variant
    model = load_character_model()
    config = RenderConfig(width=args.width, height=args.height)
    if args.out:
        result["frames"] = render_clip_video(clip, model, Path(args.out), config)
        result["out"] = str(Path(args.out).resolve())
    if args.filmstrip:
        render_filmstrip(clip, model, Path(args.filmstrip), RenderConfig(width=args.width // 2, height=args.height))
        result["filmstrip"] = str(Path(args.filmstrip).resolve())
    _emit(result, args.json)


def _read_commands() -> list[str]:
    return [line.strip() for line in sys.stdin.read().splitlines() if line.strip()]


def _cmd_embed_train(args: argparse.Namespace) -> None:
    from padl.config import apply_overrides, config_to_dict
    from padl.embedding.model import EmbeddingConfig
    from padl.embedding.train import train_embedding
    from padl.eval.report import standard_skill_texts

    overrides = config_to_dict(apply_overrides(EmbeddingConfig(), args.set)) if args.set else None
    metrics = train_embedding(
        Path(args.dataset) if args.dataset else None, Path(args.out), steps=args.steps, seed=args.seed,
        text_encoder=args.text_encoder, resume=args.resume, overrides=overrides, store_texts=standard_skill_texts(),
    )
    metrics.pop("history", None)
    _emit(metrics, args.json)


def _cmd_embed_query(args: argparse.Namespace) -> None:
    from padl.embedding.space import SkillSpace

    space = SkillSpace.load(args.checkpoint)
    commands = _read_commands()
    for command, ranking in zip(commands, space.rank(commands, args.top)):
        row = {"command": command, "ranking": [{"clip": c, "score": round(s, 6)} for c, s in ranking]}
        if args.json:
            print(json.dumps(row))
        else:
            print(command + ": " + ", ".join(f"{c} {s:.3f}" for c, s in ranking[:5]))


def _cmd_embed_encode(args: argparse.Namespace) -> None:
    from padl.embedding.space import SkillSpace

    if not args.text.strip():
        raise PadlError("the text to encode is empty")
    latent = SkillSpace.load(args.checkpoint).encode_text([args.text])[0]
    _emit({"latent": [round(float(v), 7) for v in latent]}, args.json)


def _space_dataset(dataset: str | None, config: dict):
    """The dataset a skill-space command reads: --dataset, else the checkpoint's, else the built-in one."""
    from padl.motion.dataset import load_dataset

    recorded = config.get("dataset")
    return load_dataset(Path(dataset) if dataset else (Path(recorded) if recorded else None))


def _cmd_embed_eval(args: argparse.Namespace) -> None:
    from padl.embedding.features import clip_features
    from padl.embedding.space import SkillSpace, evaluate
    from padl.motion.library import MotionLibrary

    space = SkillSpace.load(args.checkpoint)
    dataset = _space_dataset(args.dataset, space.config)
    captions = {e.id: e.captions for e in dataset.clips}
    if args.captions:
        from padl.motion.importers import load_captions

        captions = load_captions(Path(args.captions))
    unknown = set(captions) - set(space.clip_ids)
    if unknown:
        raise PadlError(f"captions name clips the checkpoint does not know: {', '.join(sorted(unknown))}")
    features = None
    if space.model is not None:
        library = MotionLibrary(dataset)
        features = dict(zip(library.clip_ids, clip_features(library, space.model.cfg.rate)))
    _emit(evaluate(space, captions, features), args.json)


def _cmd_embed_baseline(args: argparse.Namespace) -> None:
    from padl.embedding.baselines import build_baseline
    from padl.eval.report import standard_skill_texts

    result = build_baseline(args.kind, Path(args.dataset) if args.dataset else None, Path(args.out), args.text_encoder,
                            store_texts=standard_skill_texts())
    _emit(result, args.json)


def _cmd_embed_store(args: argparse.Namespace) -> None:
    from padl.checkpoint import read_checkpoint
    from padl.embedding.space import default_checkpoint_dir
    from padl.embedding.text_encoders import make_text_encoder
    from padl.embedding.text_table import TEXTS_FILE, write_text_table
    from padl.eval.report import standard_skill_texts

    folder = Path(args.checkpoint) if args.checkpoint else default_checkpoint_dir()
    config, _, _ = read_checkpoint(folder)
    if not isinstance(config.get("text_encoder"), str) or not isinstance(config.get("clip_ids"), list):
        raise PadlError(f"{folder}: not a skill-embedding checkpoint")
    if any(not t.strip() for t in args.text):
        raise PadlError("a --text is empty")
    texts = _space_dataset(args.dataset, config).captions() + standard_skill_texts() + list(args.text)
    stored = write_text_table(folder, make_text_encoder(config["text_encoder"]), texts)
    _emit({"out": str((folder / TEXTS_FILE).resolve()), "encoder": config["text_encoder"], "texts": stored}, args.json)


def _cmd_train(args: argparse.Namespace) -> int | None:
    from padl.rl.launch import TrainRequest, launch, resolve_request
    from padl.rl.recipe import config_yaml

    req = TrainRequest(out=_path(args.out), recipe=args.recipe, preset=args.preset, overrides=args.set,
                       task=args.task, samples=args.samples, num_envs=args.num_envs, seed=args.seed,
                       resume=args.resume, init=_path(args.init), dataset=_path(args.dataset),
                       embedding=_path(args.embedding), device=args.device,
                       backend=args.backend)
    if args.show_config:
        sys.stdout.write(config_yaml(resolve_request(req)))
        return
    metrics = launch(req)
    if metrics is None:  # under torchrun, rank 0 speaks for the run
        return None
    _emit(metrics, args.json)
    if metrics.get("stopped"):  # saved on SIGINT / SIGTERM: say where, exit as the signal would
        print_line(f"padl: stopped by {metrics['stopped']} at {metrics['samples']:,} samples; the run is saved in "
                   f"{metrics['checkpoint']} (padl train --out {req.out} --resume continues it)")
        return 130 if metrics["stopped"] == "SIGINT" else 143
    return None


def _cmd_export(args: argparse.Namespace) -> None:
    from padl.rl.export import export_policy

    out = Path(args.out)
    if (out / "model.pt").exists():
        raise PadlError(f"{out} already holds a checkpoint")
    export_policy(Path(args.run), out, critics=args.with_critics, mirror=args.mirror)
    _emit({"run": str(Path(args.run).resolve()), "out": str(out.resolve()), "critics": args.with_critics,
           "mirror": args.mirror or "as the run's",
           "bytes": sum(f.stat().st_size for f in out.iterdir() if f.is_file())}, args.json)


def _cmd_average(args: argparse.Namespace) -> None:
    from padl.rl.average import average_runs

    _emit(average_runs([Path(r) for r in args.runs], Path(args.out)), args.json)


def _cmd_eval_task(args: argparse.Namespace) -> None:
    import torch

    from padl.rl.evaluate import EvalConditions, evaluate_task

    torch.set_num_threads(1)
    conditions = EvalConditions(start=args.start, skill_text=args.skill_text, clips=args.clip or [],
                                distance=tuple(args.distance) if args.distance else None, goal=args.goal or [],
                                mirror=args.mirror)
    result = evaluate_task(Path(args.checkpoint), args.episodes, args.seed, conditions,
                           Path(args.embedding) if args.embedding else None,
                           Path(args.dataset) if args.dataset else None, threads=args.threads,
                           device=resolve_device(args.device), backend=args.backend)
    _emit(result, args.json)


def _compare_args(args: argparse.Namespace) -> list[tuple[Path, Path | None, str]]:
    """(checkpoint, embedding, label) of each --compare policy."""
    dirs = [Path(d) for d in args.compare]
    embs = args.embeddings or ["-"] * len(dirs)
    labels = args.labels or [d.name for d in dirs]
    if len(embs) != len(dirs) or len(labels) != len(dirs):
        raise PadlError("--embeddings and --labels need one entry per --compare folder")
    return [(d, None if e == "-" else Path(e), lab) for d, e, lab in zip(dirs, embs, labels)]


def _cmd_eval_coverage(args: argparse.Namespace) -> None:
    import torch

    from padl.eval.coverage import evaluate_coverage
    from padl.eval.plots import check_png, plot_coverage

    torch.set_num_threads(1)
    if (args.checkpoint is None) == (args.compare is None):
        raise PadlError("give --checkpoint DIR or --compare DIR [DIR ...]")
    if args.compare is None and (args.embeddings or args.labels):
        raise PadlError("--embeddings and --labels go with --compare")
    if args.plot:
        check_png(args.plot)
    runs = ([(Path(args.checkpoint), _path(args.embedding), Path(args.checkpoint).name)] if args.checkpoint
            else _compare_args(args))
    dataset = _path(args.dataset)
    results = [evaluate_coverage(ckpt, args.episodes_per_caption, emb, dataset, args.control_steps, args.seed,
                                 backend=args.backend, device=resolve_device(args.device), features=args.features)
               for ckpt, emb, _ in runs]
    if args.plot:
        plot_coverage(results, [label for _, _, label in runs], Path(args.plot))
    if args.checkpoint:
        _emit(results[0], args.json)
    else:
        _emit({"compare": {label: r for (_, _, label), r in zip(runs, results)},
               "auc": {label: r["auc"] for (_, _, label), r in zip(runs, results)}}, args.json)


def _cmd_eval_skills(args: argparse.Namespace) -> None:
    import torch

    from padl.eval.commands import confusion_lines
    from padl.eval.plots import check_png, plot_confusion
    from padl.eval.skills import evaluate_skills

    torch.set_num_threads(1)
    if args.plot:
        check_png(args.plot)
    result = evaluate_skills(Path(args.checkpoint), args.episodes_per_caption, _path(args.embedding),
                             _path(args.dataset), args.control_steps, args.seed, backend=args.backend,
                             device=resolve_device(args.device), features=args.features)
    if args.plot:
        plot_confusion(result, Path(args.plot))
    if args.json:
        _emit(result, True)
        return
    for key in ("checkpoint", "features", "trajectories", "top1", "top1_by_auc", "fall_rate"):
        print(f"{key}: {result[key]}")
    print("")
    for clip, row in result["per_clip"].items():
        print(f"{clip}: auc {row['auc']:.3f}, best-covered {row['best']}, fall rate {row['fall_rate']:.2f}")
    print("\n".join(["", *confusion_lines(result["confusion"], "caption's clip")]))


def _cmd_eval_interpolate(args: argparse.Namespace) -> None:
    import torch

    from padl.eval.interpolate import evaluate_interpolation
    from padl.eval.plots import check_png, plot_interpolation

    torch.set_num_threads(1)
    if args.plot:
        check_png(args.plot)
    result = evaluate_interpolation(Path(args.checkpoint), args.text_from, args.text_to, args.steps, args.episodes,
                                    _path(args.embedding), args.seed, args.control_steps, backend=args.backend,
                                    device=resolve_device(args.device))
    if args.plot:
        plot_interpolation(result, Path(args.plot))
    _emit(result, args.json)


def _cmd_eval_commands(args: argparse.Namespace) -> None:
    from padl.eval.commands import confusion_lines, evaluate_commands

    objects = [o.strip() for o in args.objects.split(",") if o.strip()] if args.objects else None
    result = evaluate_commands(Path(args.file), objects, args.parser)
    if args.json:
        _emit(result, True)
        return
    for key in ("file", "commands", "task_accuracy", "object_accuracy"):
        print(f"{key}: {result[key]}")
    for key, title in (("task_confusion", "task"), ("object_confusion", "object")):
        print("\n".join(["", *confusion_lines(result[key], title)]))


def _cmd_report(args: argparse.Namespace) -> None:
    import torch

    from padl.eval.report import ReportRequest, write_report

    torch.set_num_threads(1)
    compare = _compare_args(args) if args.compare else []
    if not args.compare and (args.embeddings or args.labels):
        raise PadlError("--embeddings and --labels go with --compare")
    result = write_report(ReportRequest(out=Path(args.out), policies=_path(args.policies), compare=compare,
                                        episodes=args.episodes, device=str(resolve_device(args.device))))
    _emit(result, args.json)


def _cmd_command_parse(args: argparse.Namespace) -> None:
    from padl.control.parser import CommandParser, make_backend
    from padl.control.skills import SkillVocabulary

    objects = [o.strip().lower() for o in args.objects.split(",") if o.strip()]
    backend = make_backend(args.parser)
    parser = CommandParser(objects, backend, SkillVocabulary.from_dataset(None, getattr(backend, "encoder", None)))
    for raw in sys.stdin.buffer:  # bytes: one undecodable line must not stop the others
        line = raw.decode("utf-8", errors="replace").rstrip("\n").rstrip("\r")
        try:
            result = parser.parse(line).to_json()  # checks the line first
            result["plan"] = [{"command": s.command, "task": s.task, "object": s.object, "skill": s.skill}
                              for s in parser.parse_plan(line)]
        except PadlError as exc:
            result = {"command": line, "error": str(exc)}
        if args.json:
            print(json.dumps(result), flush=True)
        elif "error" in result:
            print(f"{line!r}: error: {result['error']}", flush=True)
        else:
            print(f"{line!r}: task={result['task']} object={result['object']} skill={result['skill']}", flush=True)


def _cmd_play(args: argparse.Namespace) -> None:
    import torch

    from padl.control.play import load_script, play

    torch.set_num_threads(1)
    if args.script is not None and (args.task_command is not None or args.skill_command is not None):
        raise PadlError("give --script FILE or commands, not both")
    script = load_script(Path(args.script)) if args.script else None
    scene = _scene(args)
    result = play(Path(args.out) if args.out else None, args.seconds, args.seed, args.task_command, args.skill_command, script,
                  Path(args.policies) if args.policies else None, args.parser,
                  Path(args.embedding) if args.embedding else None, captions=not args.no_captions,
                  device=resolve_device(args.device), backend=args.backend, scene=scene,
                  routing=not args.no_routing)
    _emit(result, args.json)


def _cmd_serve(args: argparse.Namespace) -> None:
    import torch

    from padl.control.web import serve

    torch.set_num_threads(1)
    if not 0 < args.port < 65536:
        raise PadlError("--port must be in 1..65535")
    serve(args.host, args.port, Path(args.policies) if args.policies else None, args.parser,
          device=str(resolve_device(args.device)), backend=args.backend, scene=_scene(args), routing=not args.no_routing,
          scene_file=Path(args.scene) if args.scene else None)


def _scene(args: argparse.Namespace):
    """The scene file's scene, checked before anything loads (None: the default ring)."""
    from padl.control.scene_file import load_scene

    return load_scene(Path(args.scene)) if args.scene else None
