"""The ``flynn`` command: the pipeline's stages by hand, outside Snakemake.

Errors of the user's input print one line (``flynn: error: ...``) and exit with status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TypeAlias

import yaml

from flynn import __version__, layout, roster
from flynn.errors import FlynnError, InputError
from flynn.jobrun import allocator


def _config(args: argparse.Namespace) -> dict:
    from flynn import config as config_module

    root = config_module.find_repo_root()
    files = [root / "config.yaml", *args.configfile] if not args.no_default else args.configfile
    return config_module.load(*files, schema_path=root / config_module.SCHEMA_RELATIVE_PATH)


def cmd_config(args: argparse.Namespace) -> int:
    if args.markdown:
        from flynn import config as config_module

        print(config_module.schema_table(config_module.load_schema()), end="")
        return 0
    resolved = _config(args)
    from flynn.config import config_sha256

    print(yaml.safe_dump(resolved, sort_keys=False).rstrip())
    print(f"# config sha256: {config_sha256(resolved)}")
    return 0


def cmd_synthetic(args: argparse.Namespace) -> int:
    import dataclasses

    from flynn import config as config_module
    from flynn.connectome import synthetic

    given = {
        "n_neurons": args.neurons,
        "mean_out_degree": args.mean_out_degree,
        "min_synapses": args.min_synapses,
        "seed": args.seed,
    }
    defaults = config_module.synthetic_config(config_module.schema_defaults())
    cfg = dataclasses.replace(defaults, **{k: v for k, v in given.items() if v is not None})
    metadata = synthetic.generate(cfg, args.out, log=print)
    print(f"{metadata['n_neurons']} neurons, {metadata['connected_pairs']} pairs -> {args.out}")
    return 0


def cmd_prepare(args: argparse.Namespace) -> int:
    from flynn.config import prepare_config
    from flynn.connectome import prepare

    cfg = prepare_config(_config(args))
    paths = prepare.FafbPaths.in_folder(args.raw, cfg.connections_file)
    stats = prepare.run(paths, args.out, cfg, log=print)
    print(f"{stats['neurons']} neurons, {stats['connections']} connections -> {args.out}")
    return 0


def cmd_download(args: argparse.Namespace) -> int:
    from flynn.config import flywire_config
    from flynn.connectome import flywire

    cfg = flywire_config(_config(args))
    base_url = args.base_url or cfg.base_url
    names = args.file or list(flywire.required_files(cfg.connections_file))
    for name in names:
        flywire.fetch_codex_file(
            name,
            Path(args.out) / name,
            base_url=base_url,
            sha256_overrides=cfg.sha256,
            retries=cfg.retries,
            timeout_s=cfg.timeout_s,
            log=print,
        )
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    from flynn.io import read_json

    print(json.dumps(read_json(Path(args.folder) / "stats.json"), indent=2))
    return 0


def _audit_targets(args: argparse.Namespace) -> tuple[Path | None, list[str]]:
    """The crate (None: the sidecars) and the files to audit: a crate given first, or with
    --crate, is read instead of the sidecars; a crate alone audits every result of its run."""
    from flynn.provenance.crate import CRATE_NAME, run_results

    files = list(args.files)
    crate = args.crate
    if crate is None and Path(files[0]).name == CRATE_NAME:
        crate = Path(files.pop(0))
    if crate is not None and not files:
        files = run_results(crate if crate.is_absolute() else args.root / crate, args.root)
        if not files:
            raise FlynnError(f"{crate}: the run (#run) has no results to audit")
    if not files:
        raise FlynnError("flynn audit: name a result file, or a crate (ro-crate-metadata.json)")
    return crate, files


def cmd_audit(args: argparse.Namespace) -> int:
    from flynn.provenance.audit import audit, describe_break, render_tree

    crate, files = _audit_targets(args)
    reports = [audit(file, args.root, crate=crate) for file in files]
    if args.json:
        data = [report.to_json() for report in reports]
        print(json.dumps(data[0] if len(data) == 1 else data, indent=2))
    for report in reports:
        if not args.json:
            render_tree(report)
            files_seen = len(report.order)
            if report.ok:
                print(f"audit: {files_seen} files, every hash matches")
            else:
                print(f"audit: BROKEN: {describe_break(report)}")
        if not report.ok:
            print(f"flynn audit: {describe_break(report)}", file=sys.stderr)
    return 0 if all(report.ok for report in reports) else 1


def cmd_crate(args: argparse.Namespace) -> int:
    from flynn.provenance.crate import write_crate

    target = write_crate(args.results, args.out)
    graph = json.loads(target.read_text(encoding="utf-8"))["@graph"]
    types = [{e["@type"]} if isinstance(e["@type"], str) else set(e["@type"]) for e in graph]
    jobs = sum(1 for kinds in types if "CreateAction" in kinds) - 1  # less the run's own
    files = sum(1 for kinds in types if "File" in kinds)
    print(f"{jobs} jobs, {files} files, {len(graph)} entities -> {target}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from flynn.provenance.compare import compare, load_run, render

    comparison = compare(
        load_run(args.a), load_run(args.b), common_only=args.common, targets=args.lineage
    )
    if args.json:
        print(json.dumps(dataclasses.asdict(comparison), indent=2))
    else:
        print("\n".join(render(comparison, limit=args.limit)))
    return 0 if comparison.same else 1


def cmd_manifest(args: argparse.Namespace) -> int:
    from flynn.provenance.compare import write_reference

    manifest = write_reference(args.results, args.out, note=args.note)
    print(
        f"{len(manifest['files'])} files, {len(manifest['numerics'])} numerical "
        f"environment(s) -> {args.out}"
    )
    return 0


def cmd_prov(args: argparse.Namespace) -> int:
    from flynn.provenance import read_sidecar

    record = read_sidecar(args.file)
    if args.json:
        print(json.dumps(record, indent=2))
        return 0
    git = record.get("git", {})
    print(f"{record['output']}  (sha256 {record['output_sha256'][:12]})")
    print(f"  rule      {record['rule']} {record.get('wildcards') or ''}")
    print(f"  commit    {git.get('commit')}{' (dirty)' if git.get('dirty') else ''}")
    print(f"  created   {record['created_utc']}  preset {record.get('preset')}")
    for path, digest in record["inputs"].items():
        print(f"  input     {path}  (sha256 {digest[:12]})")
    return 0


EXPERT_VISION = ("full", "left_eye", "right_eye", "blind")


def cmd_episode(args: argparse.Namespace) -> int:
    if args.frame_stride < 1:
        raise FlynnError(
            f"--frame-stride {args.frame_stride}: expected a whole number of steps, at least 1 "
            "(1 films every step)"
        )
    if args.model is not None:
        return _model_episode(args)
    from flynn.analysis.figures import save_figure, trajectory_figure
    from flynn.env.arena import sample_layout
    from flynn.env.video import VIDEO_SUFFIXES
    from flynn.evaluate.expert_episode import check_output_path, run_expert_episode

    args.seed = 1 if args.seed is None else args.seed
    args.condition = args.condition or "full"
    if args.condition not in EXPERT_VISION:
        raise FlynnError(
            f"--condition {args.condition}: the expert drives with vision "
            f"{', '.join(EXPERT_VISION)} (evaluation conditions need --model)"
        )
    out = check_output_path(args.out)
    video = out if out.suffix.lower() in VIDEO_SUFFIXES else None
    result = run_expert_episode(args.seed, args.texture, args.condition, video=video)
    outcome = "reached the goal" if result.success else "did not reach the goal"
    title = (
        f"expert, seed {args.seed}, {args.texture}, {args.condition}: {outcome} in "
        f"{result.steps} steps, {result.collisions} collisions, path {result.path_length:.2f} m, "
        f"min clearance {result.trajectory['clearance'].min():.3f} m"
    )
    png = args.out.with_suffix(".png")
    figure = trajectory_figure(sample_layout(args.seed), [("expert", result.trajectory)], title)
    save_figure(figure, png)
    print(title)
    print(f"wrote {png}" + (f" and {video}" if video else ""))
    return 0


def cmd_expert_eval(args: argparse.Namespace) -> int:
    from flynn.evaluate.expert_assessment import evaluate_expert

    seeds = range(args.first_seed, args.first_seed + args.episodes)
    noise = None
    if args.noise < 0:
        raise InputError(f"--noise {args.noise:g}: expected an amplitude of 0 or more")
    if args.noise:
        from flynn.config import schema_defaults
        from flynn.evaluate.expert_episode import SteeringNoise

        dagger = schema_defaults()["dagger"]
        noise = SteeringNoise(args.noise, dagger["noise_hold_steps"], dagger["noise_period_steps"])
    summary = evaluate_expert(
        seeds,
        log=print,
        wheel_actuation=args.wheel_actuation,
        recovery=args.recovery,
        noise=noise,
    )
    print(json.dumps(summary, indent=2))
    if args.json:
        from flynn.io import write_json

        write_json(args.json, summary)
    return 0


def cmd_protocol(args: argparse.Namespace) -> int:
    from flynn import protocol

    resolved = _config(args)
    rows = protocol.compare(resolved)
    print(protocol.render(rows))
    reasons = protocol.render_deliberate(rows)
    if reasons:
        print(reasons)
    deliberate, undeclared = protocol.deliberate(rows), protocol.undeclared(rows)
    preset = resolved.get("preset")
    print(
        f"# preset {preset}: {len(rows)} protocol values: {protocol.summary(rows)}; "
        f"{len(deliberate)} deliberate deviation(s) in all (reasons above), "
        f"{len(undeclared)} deviate"
    )
    if undeclared and protocol.claims_paper(resolved):
        print(
            f"flynn protocol: preset 'paper' deviates from the paper's protocol in "
            f"{len(undeclared)} value(s), first {undeclared[0].key}",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_docs(args: argparse.Namespace) -> int:
    from flynn.provenance import published

    found = published.blocks(args.repo, published.documentation_files(args.repo))
    stale = [block for block in found if block.stale]
    if args.check:
        for block in stale:
            print(f"{block.file}: block {block.kind} ({block.source}) is stale", file=sys.stderr)
        print(f"# {len(found)} generated block(s), {len(stale)} stale")
        return 1 if stale else 0
    changed = [file for file in sorted({b.file for b in found}) if published.rewrite(file, found)]
    print(f"# {len(found)} generated block(s); rewrote {len(changed)} file(s)")
    for file in changed:
        print(file)
    return 0


def cmd_rerun(args: argparse.Namespace) -> int:
    from flynn.rerun import rerun, take_training_seed

    training_seed, snakemake_args = take_training_seed(args.snakemake_args)
    if args.training_seed is not None:
        training_seed = args.training_seed
    return rerun(args.model, snakemake_args, training_seed=training_seed)


def cmd_models_summary(args: argparse.Namespace) -> int:
    from flynn.models.registry import summary

    rows = summary(_config(args), args.connectome)
    print(f"{'model':<13}{'parameters':>12}{'neurons':>10}{'edges':>11}{'input':>8}  paper")
    for row in rows:
        neurons = f"{row['neurons']:,}" if "neurons" in row else "-"
        edges = f"{row['edges']:,}" if "edges" in row else "-"
        print(
            f"{row['model']:<13}{row['parameters']:>12,}{neurons:>10}{edges:>11}"
            f"{row['encoded_input']:>8}  {row['paper']}"
        )
    return 0


# What add_subparsers returns: each command group adds its commands to it.
Commands: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"


def _with_config(
    sub: argparse.ArgumentParser, positionals: bool = False
) -> argparse.ArgumentParser:
    """``sub`` with the options that choose the configuration (--configfile, --no-default)."""
    # As Snakemake takes it, one --configfile may name several files; a command with
    # positional arguments takes one file per --configfile, or it would swallow them.
    sub.add_argument(
        "--configfile",
        type=Path,
        nargs=1 if positionals else "+",
        action="extend",
        default=[],
        help="config overrides on top of config.yaml, in order"
        + (" (repeatable)" if positionals else " (several after one --configfile)"),
    )
    sub.add_argument(
        "--no-default",
        action="store_true",
        help="do not start from the repository's config.yaml",
    )
    return sub


def _add_config_command(commands: Commands) -> None:
    """flynn config."""
    sub = _with_config(commands.add_parser("config", help="validate and print the resolved config"))
    sub.add_argument(
        "--markdown", action="store_true", help="print every key of the schema as a table"
    )
    sub.set_defaults(run=cmd_config)


def _add_connectome_commands(commands: Commands) -> None:
    """flynn connectome synthetic / prepare / download / stats."""
    connectome = commands.add_parser("connectome", help="connectome stage").add_subparsers(
        dest="action", required=True
    )
    sub = connectome.add_parser("synthetic", help="write a synthetic FAFB-format connectome")
    sub.add_argument("out", type=Path)
    # Unset options take the schema's defaults, read only when this command runs: building
    # the parser for every other command need not load and validate the schema.
    schema = "default: the schema's"
    sub.add_argument("--neurons", type=int, help=f"{schema} connectome.synthetic.n_neurons")
    sub.add_argument(
        "--mean-out-degree", type=float, help=f"{schema} connectome.synthetic.mean_out_degree"
    )
    sub.add_argument("--min-synapses", type=int, help=f"{schema} connectome.min_synapses")
    sub.add_argument("--seed", type=int, help=f"{schema} seed")
    sub.set_defaults(run=cmd_synthetic)
    sub = _with_config(
        connectome.add_parser("prepare", help="FAFB files -> prepared wiring"), positionals=True
    )
    sub.add_argument("raw", type=Path, help="folder with the FAFB-format files")
    sub.add_argument("out", type=Path, help="output folder (neurons, weights, ports, stats)")
    sub.set_defaults(run=cmd_prepare)
    sub = _with_config(
        connectome.add_parser("download", help="download the FlyWire Codex files"),
        positionals=True,
    )
    sub.add_argument("out", type=Path)
    sub.add_argument("--base-url", help="override connectome.flywire.base_url")
    sub.add_argument("--file", action="append", help="only this file (repeatable)")
    sub.set_defaults(run=cmd_download)
    sub = connectome.add_parser("stats", help="print stats.json of a prepared wiring")
    sub.add_argument("folder", type=Path)
    sub.set_defaults(run=cmd_stats)


def _model_episode(args: argparse.Namespace) -> int:
    """flynn episode --model: one evaluation episode of a trained model, filmed."""
    import time

    from flynn import numerics

    config = _config(args)
    # The evaluation job's numerics, set before numpy and torch load, so that the replay is
    # the evaluation's record number for number.
    numerics.apply(config["reproducibility"])
    from flynn.analysis.film import write_film
    from flynn.evaluate.expert_episode import check_output_path
    from flynn.evaluate.replay import (
        evaluation_record,
        plan_episode,
        replay,
        trajectory_matches,
    )

    out = check_output_path(args.out)
    overlays = " ".join(f"--configfile {path}" for path in args.configfile)
    plan = plan_episode(
        config,
        args.results,
        args.model,
        training_seed=args.training_seed,
        iteration=args.iteration,
        condition=args.condition or "checker",
        seed=args.seed,
        eval_episode=args.eval_episode,
        rebuild_hint=f".venv/bin/snakemake --cores 2 {overlays}".rstrip(),
    )
    import torch  # noqa: F401  (prepare_job sets up torch once it is loaded)

    # As in the evaluation job: one thread, deterministic kernels, the pins checked.
    numerics.prepare_job(config["reproducibility"], 1)
    started = time.monotonic()
    film = replay(plan, log=logging.getLogger("flynn").info)
    driven = time.monotonic() - started
    written = write_film(film, out, stride=args.frame_stride)
    outcome = "reached the goal" if film.success else "did not reach the goal"
    print(
        f"{args.model} (run {plan.training_seed}, iteration {plan.iteration}), "
        f"{plan.condition}, episode seed {plan.seed}: {outcome} in {len(film.commands)} steps"
    )
    record = evaluation_record(plan, args.results)
    if plan.iteration != int(config["dagger"]["iterations"]) or record is None:
        print("no evaluation record of this checkpoint to compare the trajectory with")
    elif trajectory_matches(film, record):
        print(f"the trajectory equals the evaluation's record, all {len(record)} poses")
    else:
        raise FlynnError(
            "the replayed trajectory differs from the evaluation's record in "
            f"{layout.training_run(args.results, 'eval', plan.model, plan.training_seed)}/"
            f"{plan.condition} (rerun the evaluation with this code and configuration: "
            "flynn rerun)"
        )
    print(
        f"wrote {out}: {written} frames (driving {driven:.1f} s with the "
        f"{len(plan.shard_seeds)} episodes of its evaluation shard, frames "
        f"{time.monotonic() - started - driven:.1f} s)"
    )
    return 0


def _add_expert_commands(commands: Commands) -> None:
    """flynn episode and flynn expert-eval: the expert driving alone."""
    sub = commands.add_parser(
        "episode",
        help="drive one episode, the expert or (--model) a trained model: video or PNG",
        description="Without --model: the expert drives layout --seed (video + trajectory "
        "PNG). With --model: one evaluation episode of the model the DAG trained, driven "
        "exactly as its evaluation job drove it, filmed with the arena, what the model sees, "
        "its wheel commands against the expert's and its population activity.",
    )
    sub.add_argument("--seed", type=int, default=None, help="layout seed (default: 1)")
    sub.add_argument("--texture", choices=["checker", "realistic"], default="checker")
    sub.add_argument(
        "--condition",
        default=None,
        help="the expert's vision (full, left_eye, right_eye, blind; default full) or, with "
        "--model, an evaluation condition (default checker)",
    )
    sub.add_argument(
        "--out",
        type=Path,
        default=Path("episode.mp4"),
        help="output: .mp4 or .gif (video and the trajectory PNG beside it) or .png (only the PNG)",
    )
    sub.add_argument("--model", default=None, help="a trained model (roster name or null draw)")
    sub.add_argument("--training-seed", type=int, default=None, help="its training run")
    sub.add_argument("--iteration", type=int, default=None, help="DAgger iteration (last)")
    sub.add_argument(
        "--eval-episode", type=int, default=None, help="the N-th evaluation episode (1-based)"
    )
    sub.add_argument("--results", type=Path, default=Path(layout.RESULTS), help="the run's folder")
    sub.add_argument("--frame-stride", type=int, default=1, help="film every N-th step")
    _with_config(sub)
    sub.set_defaults(run=cmd_episode)

    sub = commands.add_parser("expert-eval", help="expert success rate over random layouts")
    sub.add_argument("--episodes", type=int, default=200)
    sub.add_argument(
        "--first-seed",
        type=int,
        default=10_000_000,
        help="layout seeds first-seed.. (far from training/evaluation seeds)",
    )
    sub.add_argument(
        "--wheel-actuation",
        choices=["velocity", "torque"],
        default=None,
        help="the wheels' actuators (default: the arena's, flynn.env.arena.WHEEL_ACTUATION)",
    )
    sub.add_argument(
        "--recovery",
        default="authors",
        help="the teacher's collision recovery: authors (the default) or turn "
        "(flynn.expert.recovery.RECOVERIES)",
    )
    sub.add_argument(
        "--noise",
        type=float,
        default=0.0,
        metavar="AMPLITUDE",
        help="DAgger's held steering noise of this mean amplitude (x the maximum wheel speed; "
        "hold and period the default preset's), which makes the recovery act",
    )
    sub.add_argument("--json", type=Path)
    sub.set_defaults(run=cmd_expert_eval)


def _add_models_commands(commands: Commands) -> None:
    """flynn models summary."""
    models = commands.add_parser("models", help="the policies").add_subparsers(
        dest="action", required=True
    )
    sub = _with_config(models.add_parser("summary", help="parameters, neurons, edges, input size"))
    folders = [f"{wiring}/" for wiring in roster.wirings()]
    listed = f"{', '.join(folders[:-1])} and {folders[-1]}" if len(folders) > 1 else folders[0]
    sub.add_argument(
        "--connectome",
        type=Path,
        default=Path(layout.wirings_folder(layout.RESULTS)),
        help=f"folder holding the prepared {listed} wirings",
    )
    sub.set_defaults(run=cmd_models_summary)


def _add_provenance_commands(commands: Commands) -> None:
    """flynn prov / audit / crate / compare / manifest: where results come from and how runs
    differ."""
    sub = commands.add_parser("prov", help="show the provenance sidecar of a result file")
    sub.add_argument("file", type=Path)
    sub.add_argument("--json", action="store_true")
    sub.set_defaults(run=cmd_prov)

    sub = commands.add_parser(
        "audit",
        help="walk a result's provenance back to the raw files and check every hash",
        description="Exit 0 when every file of the lineage matches its recorded hashes; 1 and "
        "the first broken link otherwise.",
    )
    sub.add_argument(
        "files",
        nargs="+",
        metavar="FILE",
        help="a result file, e.g. results/table1.tex (several: each is audited); a crate "
        "(results/ro-crate-metadata.json) first: its records instead of the sidecars, and "
        "alone, every result of its run",
    )
    sub.add_argument(
        "--crate", type=Path, help="audit through this RO-Crate instead of the sidecars"
    )
    sub.add_argument(
        "--root", type=Path, default=Path("."), help="where Snakemake ran (default: here)"
    )
    sub.add_argument("--json", action="store_true", help="machine-readable report")
    sub.set_defaults(run=cmd_audit)

    sub = commands.add_parser(
        "crate",
        help="write the Workflow Run RO-Crate of a results folder from its sidecars",
        description="Writes RESULTS/ro-crate-metadata.json (Provenance Run Crate 0.5): every "
        "job of the run as a CreateAction with its inputs, outputs, parameters and times, "
        "every file with its sha256, read from the provenance sidecars alone.",
    )
    sub.add_argument("results", type=Path, help="the run's results folder")
    sub.add_argument(
        "--out", type=Path, help="where to write it (default: RESULTS/ro-crate-metadata.json)"
    )
    sub.set_defaults(run=cmd_crate)

    sub = commands.add_parser(
        "compare",
        help="compare two runs: the outputs that differ, in DAG order, and why",
        description="A and B are results folders (their sidecars are read) or manifests "
        "(results/provenance/manifest.json, or a published one such as "
        "docs/reference/default-manifest.json). Prints the outputs that differ in DAG order; "
        "for each one whose inputs match, what else differs: code, job configuration, or "
        "only the numerical environment (which field). Exit 0 when every output matches.",
    )
    sub.add_argument("a", type=Path, help="a results folder or manifest")
    sub.add_argument("b", type=Path, help="a results folder or manifest")
    sub.add_argument("--common", action="store_true", help="compare only the files both runs have")
    sub.add_argument(
        "--lineage",
        action="append",
        default=[],
        metavar="FILE",
        help="compare only FILE (a path inside the results folder, e.g. table1.csv) and what "
        "it was made from; repeatable",
    )
    sub.add_argument("--limit", type=int, default=40, help="differences printed at most")
    sub.add_argument("--json", action="store_true", help="machine-readable comparison")
    sub.set_defaults(run=cmd_compare)

    sub = commands.add_parser(
        "manifest",
        help="write a publishable manifest of a run (output hashes, numerical environment)",
    )
    sub.add_argument("results", type=Path, help="the run's results folder")
    sub.add_argument("out", type=Path, help="the manifest to write (JSON)")
    sub.add_argument("--note", default="", help="what the run was (commit, machine)")
    sub.set_defaults(run=cmd_manifest)


def _add_protocol_command(commands: Commands) -> None:
    """flynn protocol."""
    sub = _with_config(
        commands.add_parser(
            "protocol",
            help="compare the resolved configuration with the paper's protocol",
            description="Resolves config.yaml plus the --configfile overlays as Snakemake does "
            "and prints, for every value the paper (or the authors' code) fixes, the paper's "
            "value, this configuration's and whether they agree, then the deliberate "
            "deviations with their reasons. Exit 1 when a preset named 'paper' deviates "
            "where the protocol gives no reason.",
        )
    )
    sub.set_defaults(run=cmd_protocol)


def _add_docs_command(commands: Commands) -> None:
    """flynn docs."""
    sub = commands.add_parser(
        "docs",
        help="write the run numbers the README and docs/ quote, from docs/reference/",
        description="Rewrites every generated block (<!-- generated: KIND RECORD --> ... "
        "<!-- end generated -->) of README.md, docs/ and config/ from its reference record, "
        "with the commit and machine that measured it. --check: change nothing, exit 1 "
        "when a block is stale.",
    )
    sub.add_argument("--check", action="store_true", help="only report stale blocks")
    sub.add_argument("--repo", type=Path, default=Path("."), help="the checkout (default: .)")
    sub.set_defaults(run=cmd_docs)


def _add_rerun_command(commands: Commands) -> None:
    """flynn rerun."""
    sub = commands.add_parser(
        "rerun",
        help="retrain and re-evaluate one model, rebuild what gathers all models, audit Table 1",
        description="Forces MODEL's branch (DAgger and evaluation), runs Snakemake on its "
        "default target (Table 1, the figures, the analysis), then audits results/table1.tex; "
        "exit 1 when the branch is unfinished or the audit fails. After an interruption, "
        "run it again: it goes on from where it stopped. "
        "Arguments after MODEL go to Snakemake (e.g. --configfile config/tiny.yaml), except "
        "--training-seed.",
    )
    sub.add_argument(
        "--training-seed",
        type=int,
        default=None,
        metavar="K",
        help="rerun only the training run K of dagger.training_seeds (default: all runs)",
    )
    sub.add_argument("model", choices=roster.by_family())
    sub.add_argument("snakemake_args", nargs=argparse.REMAINDER, help="passed to Snakemake")
    sub.set_defaults(run=cmd_rerun)


def cmd_tracking_close_stale(args: argparse.Namespace) -> int:
    from flynn import tracking

    target = tracking.TrackingTarget(args.uri, tracking.EXPERIMENT_PREFIX)
    try:
        closed = tracking.close_stale(target, every_host=args.every_host)
    except FlynnError:
        raise
    except Exception as error:  # MLflow's, SQLAlchemy's or the HTTP client's: one line
        raise FlynnError(
            f"tracking store {args.uri}: not reachable or not writable "
            f"({type(error).__name__}: {tracking.first_line(error)})"
        ) from None
    print(f"{closed} run(s) left RUNNING by killed jobs closed as FAILED in {args.uri}")
    return 0


def _add_tracking_commands(commands: Commands) -> None:
    """flynn tracking ..."""
    tracking_commands = commands.add_parser(
        "tracking", help="the MLflow store of the runs"
    ).add_subparsers(dest="tracking_command", required=True)
    sub = tracking_commands.add_parser(
        "close-stale",
        help="close the runs that killed jobs left RUNNING as FAILED",
        description="A job killed while it wrote its MLflow run leaves it RUNNING; the next "
        "tracked job's write closes it, and so does this command.",
    )
    sub.add_argument(
        "--uri",
        default="sqlite:///results/mlflow.db",
        help="the MLflow store (default: the embedded store of the run in ./results)",
    )
    sub.add_argument(
        "--every-host",
        action="store_true",
        help="also close the RUNNING runs other hosts started (a store shared by cluster "
        "nodes; only when no job runs anywhere)",
    )
    sub.set_defaults(run=cmd_tracking_close_stale)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flynn`` command: each command group adds its commands."""
    parser = argparse.ArgumentParser(prog="flynn", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"flynn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for add_commands in (
        _add_config_command,
        _add_connectome_commands,
        _add_expert_commands,
        _add_models_commands,
        _add_provenance_commands,
        _add_protocol_command,
        _add_docs_command,
        _add_rerun_command,
        _add_tracking_commands,
    ):
        add_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flynn`` console script."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args = build_parser().parse_args(argv)
    allocator.keep_freed_memory()
    try:
        return int(args.run(args))
    except FlynnError as error:
        print(f"flynn: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
