"""The ``qann`` command line.

    qann world generate --seed S --out FILE     a valid random world
    qann world validate FILE|DIR...             exit 0 when all are valid, else 1
    qann world render FILE --out PNG            the world, its tasks and optimal paths
    qann world import MAP.yaml --out FILE       a ROS map_server map (PGM/PNG) as a world
    qann bench env                              env steps/s against raw pymunk
    qann bench qlearn                           Q-learning steps/s against the env alone
    qann bench ann                              ANN inference per step against the env step
    qann bench planner                          planner time and memory for 15 to 2,000 obstacles
    qann bench rollouts                         batched engine robot-steps/s per controller and map size
    qann bench replay                           greedy rollouts with the cycle replay on and off
    qann evaluate --worlds PATH... --out DIR    every method on any world files
    qann sweep -m key=v1,v2 ...                 Hydra multirun of the whole pipeline (joblib launcher)
    qann sweep-report DIR                       a multirun's jobs as one table and figures
    qann sweep-best DIR --out FILE              a sweep's best point as a config file
    qann params                                 compose params.yaml from conf/ (as DVC does)
    qann cache verify|prune DIR                 check a stage cache's entries; trim it by age or size

Commands that need config read the ``params.yaml`` of the current folder when there is one
(``--params`` names another), else they compose ``conf/`` (of the current folder, or of the
repository this package was installed from).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .core.config import ConfigError, load_params
from .core.errors import QannError

REPO_CONF = Path(__file__).resolve().parents[2] / "conf"  # an editable install's repository


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in one line (``qann world validate: error: argument
    --robot-radius: ...``) instead of the usage block and the line."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, low: float | None, strict: bool, integer: bool, what: str):
    import math

    try:
        value = int(text, 10) if integer else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text[:40]!r}") from None
    if not math.isfinite(value) or (low is not None and (value <= low if strict else value < low)):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text[:40]!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (a radius, a distance)."""
    return _number(text, 0.0, True, False, "a finite number > 0")


def nonneg_float(text: str) -> float:
    return _number(text, 0.0, False, False, "a finite number >= 0")


def finite_float(text: str) -> float:
    return _number(text, None, False, False, "a finite number")


def nonneg_int(text: str) -> int:
    """An integer >= 0 (a seed, a count that may be zero)."""
    return _number(text, 0, False, True, "an integer >= 0")


def positive_int(text: str) -> int:
    return _number(text, 0, True, True, "an integer >= 1")


def config_dir() -> Path:
    """``./conf`` when there is one, else the repository's ``conf/``."""
    for d in (Path("conf"), REPO_CONF):
        if (d / "config.yaml").is_file():
            return d
    raise ConfigError("conf/: not found here nor beside the installed package (run from the repository root, "
                      "or pass --params FILE)")


def _params(path: str | None) -> dict[str, Any]:
    import yaml

    if path is not None:
        return load_params(path)
    if Path("params.yaml").is_file():
        return load_params("params.yaml")
    return yaml.safe_load(compose_params(config_dir()))


def _config(path: str | None):
    from .pipeline.settings import load_config

    return load_config(_params(path))


def _world_sections(params: dict):
    """``env`` and ``worlds`` only, validated: what the world commands read (they need not
    import the learners' modules, torch among them, to check a map)."""
    from types import SimpleNamespace

    from .core.config import section
    from .envs.config import EnvConfig
    from .worlds import WorldsConfig

    return SimpleNamespace(env=section(params, "env", EnvConfig), worlds=section(params, "worlds", WorldsConfig))


def _config_of(params: dict):
    from .pipeline.settings import load_config

    return load_config(params)


def cmd_world_generate(args) -> int:
    import numpy as np

    from .worlds import GenerationError, generate_world, save_world

    cfg = _config(args.params)
    gen, radius = cfg.worlds.generator, cfg.env.robot.radius
    try:
        world = generate_world(np.random.default_rng(args.seed), gen, radius, args.goals, args.starts_per_goal)
    except GenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    save_world(world, args.out)
    print(f"{args.out}: {len(world.obstacles)} obstacles, {len(world.tasks)} tasks (seed {args.seed})")
    return 0


def cmd_world_validate(args) -> int:
    from .worlds import WorldError, load_world, world_files

    cfg = _world_sections(_params(args.params))
    radius = args.robot_radius if args.robot_radius is not None else cfg.env.robot.radius
    files = world_files(args.files)
    if not files:
        print("error: no world files given (folders are searched for *.json)", file=sys.stderr)
        return 1
    bad = 0
    for f in files:
        try:
            w = load_world(f, robot_radius=radius, check_reachable=not args.no_reachability,
                           limits=cfg.worlds.limits)
        except WorldError as exc:
            bad += 1
            for line in str(exc).splitlines():
                print(line)
            continue
        if not args.quiet:
            print(f"{f}: ok ({len(w.obstacles)} obstacles, {len(w.tasks)} tasks)")
    print(f"{len(files) - bad} of {len(files)} world files valid (robot radius {radius} m)", file=sys.stderr)
    return 1 if bad else 0


def cmd_world_import(args) -> int:
    from .worlds import WorldError, save_world
    from .worlds.rosmap import import_map

    cfg = _world_sections(_params(args.params))
    radius = args.robot_radius if args.robot_radius is not None else cfg.env.robot.radius
    try:  # import_map checks every argument (--task's count included) before any work
        world, summary = import_map(args.map, tasks=args.tasks, seed=args.seed, given=args.task, robot_radius=radius,
                                    unknown=args.unknown, min_distance=args.min_distance,
                                    clearance=cfg.worlds.generator.start_clearance,
                                    max_attempts=cfg.worlds.generator.max_attempts, limits=cfg.worlds.limits)
    except WorldError as exc:
        print(exc, file=sys.stderr)
        return 1
    save_world(world, args.out)
    px, size = summary["pixels"], summary["size_m"]
    print(f"{args.out}: {px[0]} x {px[1]} pixels ({size[0]:g} x {size[1]:g} m, origin {summary['origin']}), "
          f"{summary['occupied_pixels']:,} occupied pixels as {summary['rectangles']:,} rectangles, "
          f"{summary['tasks']} tasks (seed {args.seed}); valid for robot radius {radius} m")
    return 0


def cmd_world_render(args) -> int:
    from .envs.render import render_world_png
    from .worlds import WorldError, load_world

    cfg = _world_sections(_params(args.params))
    radius = args.robot_radius if args.robot_radius is not None else cfg.env.robot.radius
    try:
        world = load_world(args.file, robot_radius=radius, limits=cfg.worlds.limits)
    except WorldError as exc:
        print(exc, file=sys.stderr)
        return 1
    render_world_png(world, args.out, robot_radius=radius, with_paths=not args.no_paths, title=str(args.file))
    print(f"wrote {args.out}")
    return 0


def cmd_bench_env(args) -> int:
    from .bench import bench_env, print_env

    print_env(bench_env(steps=args.steps, repeats=args.repeats, seed=args.seed))
    return 0


def cmd_bench_qlearn(args) -> int:
    from .bench import bench_qlearn, print_qlearn

    print_qlearn(bench_qlearn(episodes=args.episodes, repeats=args.repeats, seed=args.seed, preset=args.preset))
    return 0


def cmd_bench_ann(args) -> int:
    from .bench import bench_ann, print_ann

    print_ann(bench_ann(steps=args.steps, repeats=args.repeats, seed=args.seed))
    return 0


def world_spec(text: str) -> tuple[int, float]:
    from .bench import parse_world_spec

    try:
        return parse_world_spec(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cmd_bench_rollouts(args) -> int:
    from .bench import bench_physics, bench_rollouts, print_physics, print_rollouts

    print_rollouts(bench_rollouts(slots=args.slots, controllers=args.controllers, sizes=args.sizes,
                                  max_steps=args.max_steps, episodes=args.episodes, repeats=args.repeats,
                                  seed=args.seed))
    print_physics(bench_physics(sizes=args.sizes, seed=args.seed))
    return 0


def cmd_bench_replay(args) -> int:
    from .bench import bench_replay, print_replay

    print_replay(bench_replay(tables=args.tables, repeats=args.repeats, max_steps=args.max_steps, seed=args.seed))
    return 0


def cmd_bench_planner(args) -> int:
    from .bench import bench_planner, print_planner

    print_planner(bench_planner(sizes=args.sizes, repeats=args.repeats, seed=args.seed))
    return 0


TRAJECTORY_FIGURES = 3  # as many as the report draws


def _evaluate_figures(summary: dict, worlds, outputs, e_cfg, folder: Path) -> list[Path]:
    """``qann evaluate``'s figures, as the report draws them: every method's success, SPL and path
    ratio with their intervals (``summary.png``), the same under each sensor perturbation
    (``robustness.png``, when any ran), and the trajectories of the first kept tasks
    (``trajectories_<world>_<task>.png``, at most :data:`TRAJECTORY_FIGURES`; every kept task's
    path is in the trajectories CSV)."""
    import pandas as pd

    from .reporting.report import robustness_figure, summary_figure, trajectory_figure

    folder.mkdir(parents=True, exist_ok=True)
    out = [folder / "summary.png"]
    summary_figure(summary, out[0])
    if len(summary.get("robustness", {})) > 1:
        out.append(folder / "robustness.png")
        robustness_figure(summary, out[-1])
    traj = pd.read_csv(outputs.trajectories)
    by_name = dict(worlds)
    drawn = 0
    for (name, task), d in traj.groupby(["world", "task"], sort=False):
        if name in by_name and drawn < TRAJECTORY_FIGURES:
            drawn += 1
            out.append(folder / f"trajectories_{name}_{task}.png")
            trajectory_figure(by_name[name], d, int(task), f"{name} task {task}: every method and the optimal path",
                              out[-1])
    return out


def _register_sb3(path: Path, algo: str, activation: str | None, trust_pickle: bool = False) -> str:
    """An SB3 zip trained elsewhere as a method named ``<algo>_<file stem>``: an ``MlpPolicy`` read
    without unpickling (learners/sb3_models.py), or with ``--trust-pickle`` any policy through
    SB3's own ``load`` (which unpickles the zip). Read here once, so a bad zip is one line before
    any world is planned."""
    from .evaluation.methods import register
    from .learners.sb3_models import SB3PolicyController, TrustedSB3Controller, load_sb3_policy, load_trusted

    if trust_pickle:
        load_trusted(path, algo)

        def factory(env_cfg, eval_cfg):
            return TrustedSB3Controller(env_cfg.goal_radius, load_trusted(path, algo))
    else:
        load_sb3_policy(path, algo, activation)

        def factory(env_cfg, eval_cfg):
            return SB3PolicyController(env_cfg.goal_radius, *load_sb3_policy(path, algo, activation))

    return register(f"{algo}_{path.stem}", factory, f"{algo.upper()} ({path.name})")


def _evaluate_methods(args, e_data: dict) -> None:
    """``--methods`` and ``--sb3`` into ``e_data["methods"]``: a ``module:function`` entry names a
    factory of the user's own code, imported on the user's word; each ``--sb3`` zip is a method
    beside the others (evaluation/methods.py)."""
    from .evaluation.evaluation import EvaluateConfig
    from .evaluation.methods import register_factory

    if args.methods:
        e_data["methods"] = [register_factory(m) if ":" in m else m
                             for m in (t.strip() for t in args.methods.split(",")) if m]
    if args.trust_pickle:
        if not args.sb3:
            raise QannError("--trust-pickle applies to --sb3 models only, and none was given")
        if args.activation:
            raise QannError("--activation is for the weights-only reader; with --trust-pickle SB3's policy runs itself")
        print("--trust-pickle: the --sb3 zips are loaded with SB3's load(), which unpickles them and so runs any "
              "code they hold: use it only for files you trust", file=sys.stderr)
    sb3 = [_register_sb3(Path(p), args.algo, args.activation, args.trust_pickle) for p in args.sb3 or ()]
    if sb3:
        e_data["methods"] = [*(e_data.get("methods") or EvaluateConfig().methods), *sb3]


def cmd_evaluate(args) -> int:
    from dataclasses import replace

    from .core.config import parse
    from .core.errors import QannError
    from .core.io import check_writable
    from .core.paths import Paths
    from .evaluation.evaluation import (
        EvalOutputs,
        EvaluateConfig,
        EvaluationError,
        PerturbationConfig,
        check_models,
        load_worlds_for_eval,
        model_files,
        run_evaluation,
    )

    params = _params(args.params)
    cfg = _config_of(params)
    check_writable(args.out)  # before any work, not after the whole evaluation
    e_data = dict(params.get("evaluate") or {})
    try:
        _evaluate_methods(args, e_data)
    except QannError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.on_invalid:
        e_data["on_invalid_world"] = args.on_invalid
    e_cfg = parse(EvaluateConfig, e_data, "evaluate")
    # on a user's maps the perturbations run only when asked for
    e_cfg = replace(e_cfg, perturbations=tuple(PerturbationConfig.from_text(t) for t in args.perturb or ()))
    paths = Paths(params)
    from .core.seeds import seeds_of

    if args.models:  # a user's folder: one set of files
        files = {0: model_files(paths, args.models)}
    else:  # the pipeline's, every training seed
        files = {s: model_files(paths.seed(s)) for s in seeds_of(params)}
    outputs = EvalOutputs.in_dir(paths, args.out)
    try:
        check_models(files, cfg.env, e_cfg)  # a bad model file: one line before the worlds are planned
        worlds, bad = load_worlds_for_eval(args.worlds, cfg.env.robot.radius, e_cfg.on_invalid_world,
                                          limits=cfg.worlds.limits)
        for line in bad:
            print(f"skipped: {line}", file=sys.stderr)
        summary = run_evaluation(worlds, files, cfg.env, cfg.reward, e_cfg, outputs, progress=not args.quiet,
                                 extra={"skipped_worlds": bad})
    except EvaluationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    _print_summary(summary)
    figures = _evaluate_figures(summary, worlds, outputs, e_cfg, Path(args.out) / "figures")
    print(f"wrote {outputs.episodes}, {outputs.trajectories.name}, {outputs.summary.name} ({len(worlds)} worlds, "
          f"{len(bad)} skipped) and {len(figures)} figures in {Path(args.out) / 'figures'}")
    return 0


def _print_summary(summary: dict) -> None:
    """``qann evaluate``'s table: a line per method, then each sensor perturbation's success rates."""
    for m, v in summary["methods"].items():
        pr = v["path_ratio"]["value"]
        print(f"{m:18s} success {v['success_rate']['value']:.2f}  collisions {v['collision_rate']['value']:.2f}  "
              f"SPL {v['spl']['value']:.2f}  path ratio {'n/a' if pr is None else f'{pr:.3f}'}  (n = {v['n_episodes']})")
    for cname, per in list(summary["robustness"].items())[1:]:
        print(f"under {cname}: " + ", ".join(f"{m} {v['success_rate']['value']:.2f}" for m, v in per.items()))


def cmd_sweep_report(args) -> int:
    from .sweeps.sweep_report import SweepReportError, sweep_report

    try:
        res = sweep_report(args.dir, args.out, sort=args.sort, best=args.best)
    except (FileNotFoundError, SweepReportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    out = args.out or args.dir
    print(f"{res['jobs']} jobs, swept {', '.join(res['keys']) or 'nothing'}: wrote {out}/sweep.csv, "
          f"sweep_summary.csv, sweep.md and {len(res['figures'])} figures")
    print(res["markdown"])
    return 0


def cmd_power(args) -> int:
    from .core.io import atomic_write_json, atomic_write_text
    from .sweeps.sweep_report import SweepReportError, power_analysis, power_conf, power_page

    try:
        res = power_analysis(args.job, args.test_worlds)
    except (SweepReportError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    page = power_page(res)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out / "pilot.json", res)
        atomic_write_text(out / "README.md", page)
    if args.conf:
        atomic_write_text(Path(args.conf), power_conf(res))
    print(page)
    return 0


def cmd_replication(args) -> int:
    from .core.io import atomic_write_json, atomic_write_text
    from .sweeps.sweep_report import SweepReportError, replication_page, run_verdicts

    try:
        a, b = run_verdicts(args.a), run_verdicts(args.b)
    except SweepReportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if set(a["seeds"] or []) & set(b["seeds"] or []):
        print(f"error: the two runs share seeds ({sorted(set(a['seeds']) & set(b['seeds']))}): a replication needs "
              "disjoint seed sets", file=sys.stderr)
        return 1
    page, rows = replication_page(a, b)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out / "verdicts.json", {"a": a, "b": b, "rows": rows})
        atomic_write_text(out / "README.md", page)
    print(page)
    return 0


def _shown(folder) -> str:
    """``folder`` as a file committed beside it may name it: relative to the working folder when
    inside it (no machine's absolute path in the repository), else as given."""
    p = Path(folder).resolve()
    try:
        return p.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(folder)


def cmd_sweep_best(args) -> int:
    from .sweeps.sweep_report import SweepReportError, best_overrides, write_point

    try:
        overrides, objective, value = best_overrides(args.dir, args.objective)
    except (FileNotFoundError, SweepReportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    write_point(overrides, args.out, f"The best point of {_shown(args.dir)} by {objective} ({value:.4f}), written by "
                                     f"`qann sweep-best`:\n" + " ".join(overrides))
    print(f"{args.dir}: best {objective} {value:.4f} with {' '.join(overrides) or 'the defaults'}; wrote {args.out}")
    return 0


def _cache(folder: str):
    from .core.errors import MissingInputError, QannError
    from .sweeps.stagecache import MARKER, StageCache

    if not Path(folder).is_dir():
        raise MissingInputError(folder, "no such folder (a stage cache: sweep.cache)")
    store = StageCache(folder)
    if not store.is_cache():  # never remove anything from a folder that is not one (a multirun, a home)
        raise QannError(f"{folder}: not a stage cache (no {MARKER} file; sweep.cache names the folder)")
    return store


def cmd_cache_verify(args) -> int:
    store = _cache(args.dir)
    bad = store.verify(drop=args.drop)
    for entry, problem, dropped in bad:
        print(f"{entry}: {problem}" + ("; dropped" if dropped else "; kept: a job holds it" if args.drop else ""))
    kept = sum(1 for *_, dropped in bad if not dropped)
    print(f"{len(store.entries())} entries, {len(bad)} bad ({len(bad) - kept} dropped), {len(store.leftovers())} "
          "unfinished temporary folders (`qann cache prune` removes them)", file=sys.stderr)
    return 1 if kept else 0


def cmd_cache_prune(args) -> int:
    if args.unused_days is None and args.max_size is None:
        print("error: give --unused-days, --max-size or both", file=sys.stderr)
        return 2
    store = _cache(args.dir)
    max_bytes = None if args.max_size is None else int(min(args.max_size * 1e9, 2.0 ** 62))
    removed = store.prune(unused_days=args.unused_days, max_bytes=max_bytes)
    for entry, size in removed:
        print(f"removed {entry} ({size / 1e6:.1f} MB)")
    print(f"{len(removed)} entries removed ({sum(s for _, s in removed) / 1e6:.1f} MB), "
          f"{len(store.entries())} kept", file=sys.stderr)
    return 0


def compose_params(config_dir: str | Path = "conf", overrides: list[str] | None = None) -> str:
    """The YAML that DVC's Hydra composition writes to params.yaml (compose, resolve, dump)."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(str(Path(config_dir).resolve()), version_base=None):
            cfg = compose(config_name="config", overrides=list(overrides or []))
        OmegaConf.to_container(cfg, resolve=True)  # its errors name the key; resolve's do not
        OmegaConf.resolve(cfg)
    except (HydraException, OmegaConfBaseException) as exc:
        from .core.config import omegaconf_message

        raise ConfigError(omegaconf_message(exc)) from None
    return OmegaConf.to_yaml(cfg)



def cmd_params(args) -> int:
    from .core.io import atomic_write_text

    text = compose_params(args.config_dir, args.overrides)
    if args.check:
        current = Path(args.out).read_text(encoding="utf-8") if Path(args.out).exists() else ""
        if current != text:
            print(f"{args.out} is out of date with {args.config_dir}/: run `qann params`", file=sys.stderr)
            return 1
        print(f"{args.out} is up to date")
        return 0
    atomic_write_text(args.out, text)
    print(f"wrote {args.out} from {args.config_dir}/")
    return 0


def _world_generate_parser(world) -> None:
    """``qann world generate``: a valid random world from a seed."""
    g = world.add_parser("generate", help="write a valid random world")
    g.add_argument("--seed", type=nonneg_int, required=True, help="the generator's seed (same seed, same world)")
    g.add_argument("--out", required=True, help="the world file to write (JSON, qann-world/1)")
    g.add_argument("--goals", type=positive_int, default=5, help="distinct goals (default 5)")
    g.add_argument("--starts-per-goal", type=positive_int, default=1, help="start points per goal (default 1)")
    g.add_argument("--params", help="params file for worlds.generator and env.robot (default ./params.yaml)")
    g.set_defaults(func=cmd_world_generate)


def _world_validate_parser(world) -> None:
    """``qann world validate``: check world files or folders of them."""
    v = world.add_parser("validate", help="check world files; exit 1 if any is invalid")
    v.add_argument("files", nargs="+", help="world files or folders of *.json")
    v.add_argument("--robot-radius", type=positive_float, help="[m] default env.robot.radius")
    v.add_argument("--no-reachability", action="store_true", help="skip the planner's reachability proof")
    v.add_argument("--quiet", "-q", action="store_true", help="print problems only")
    v.add_argument("--params", help="params file for env.robot and worlds.limits (default ./params.yaml)")
    v.set_defaults(func=cmd_world_validate)


def _world_import_parser(world) -> None:
    """``qann world import``: a ROS map_server map as a world file."""
    im = world.add_parser("import", help="a ROS map_server map (YAML + PGM/PNG) as a world file")
    im.add_argument("map", help="the map's YAML (image, resolution, origin, negate, occupied_thresh, free_thresh)")
    im.add_argument("--out", required=True, help="the world file to write (JSON)")
    im.add_argument("--tasks", type=nonneg_int, default=0, help="tasks to sample in free space (default 0)")
    im.add_argument("--seed", type=nonneg_int, default=0, help="the sampling seed")
    im.add_argument("--task", type=finite_float, nargs="+", action="append", default=[], metavar="V",
                    help="a task SX SY GX GY [HEADING] in the map frame [m, rad]; repeat for more")
    im.add_argument("--unknown", choices=["occupied", "free"], default="occupied",
                    help="how to read unknown pixels (default: occupied)")
    im.add_argument("--min-distance", type=nonneg_float, default=None,
                    help="[m] least start-goal distance of sampled tasks (default: 0.4 x the diagonal of the "
                         "box round the free space clear for a task)")
    im.add_argument("--robot-radius", type=positive_float, default=None,
                    help="[m] the clearance the tasks and the check need (default env.robot.radius)")
    im.add_argument("--params", default=None, help="params file for env.robot and worlds.limits (default ./params.yaml)")
    im.set_defaults(func=cmd_world_import)


def _world_render_parser(world) -> None:
    """``qann world render``: a world file drawn to PNG."""
    r = world.add_parser("render", help="draw a world file to PNG")
    r.add_argument("file", help="the world file to draw")
    r.add_argument("--out", required=True, help="the PNG to write")
    r.add_argument("--no-paths", action="store_true", help="leave out the optimal paths")
    r.add_argument("--robot-radius", type=positive_float, help="[m] the radius the optimal paths keep clear "
                   "(default env.robot.radius)")
    r.add_argument("--params", help="params file for env.robot and worlds.limits (default ./params.yaml)")
    r.set_defaults(func=cmd_world_render)


def _world_parser(sub) -> None:
    """``qann world`` and its subcommands: make, check, import and draw world files."""
    world = sub.add_parser("world", help="make, check and draw world files").add_subparsers(dest="sub", required=True)
    _world_generate_parser(world)
    _world_validate_parser(world)
    _world_import_parser(world)
    _world_render_parser(world)


def _bench_env_parser(bench) -> None:
    """``qann bench env``: env steps/s against raw pymunk."""
    be = bench.add_parser("env", help="env steps/s against the raw pymunk loop")
    be.add_argument("--steps", type=positive_int, default=50_000, help="env steps per run (default 50000)")
    be.add_argument("--repeats", type=positive_int, default=3, help="runs; the medians are printed (default 3)")
    be.add_argument("--seed", type=nonneg_int, default=0, help="the world's and the actions' seed (default 0)")
    be.set_defaults(func=cmd_bench_env)


def _bench_qlearn_parser(bench) -> None:
    """``qann bench qlearn``: Q-learning steps/s against the env alone."""
    bq = bench.add_parser("qlearn", help="Q-learning steps/s against the env's raw step rate")
    bq.add_argument("--episodes", type=positive_int, default=2000, help="Q-learning episodes per run (default 2000)")
    bq.add_argument("--repeats", type=positive_int, default=3, help="runs; the medians are printed (default 3)")
    bq.add_argument("--seed", type=nonneg_int, default=0, help="the world's and the learner's seed (default 0)")
    bq.add_argument("--preset", choices=["paper", "signed"], default="paper",
                    help="the quantization preset (conf/quantization; default paper)")
    bq.set_defaults(func=cmd_bench_qlearn)


def _bench_ann_parser(bench) -> None:
    """``qann bench ann``: ANN inference per step against the env step."""
    ba = bench.add_parser("ann", help="ANN inference per step against the env step")
    ba.add_argument("--steps", type=positive_int, default=20_000, help="observations per run (default 20000)")
    ba.add_argument("--repeats", type=positive_int, default=3, help="runs; the medians are printed (default 3)")
    ba.add_argument("--seed", type=nonneg_int, default=0, help="the world's and the weights' seed (default 0)")
    ba.set_defaults(func=cmd_bench_ann)


def _bench_rollouts_parser(bench) -> None:
    """``qann bench rollouts``: batched engine robot-steps/s per controller and map size."""
    br = bench.add_parser("rollouts", help="batched engine robot-steps/s per controller against the env path")
    br.add_argument("--slots", type=positive_int, nargs="+", default=[1, 100, 500, 1000], metavar="N",
                    help="robots stepped at once (default: 1 100 500 1000)")
    br.add_argument("--controllers", nargs="+", default=["q_only", "q_ann", "dqn", "straight_to_goal", "bug2", "random"],
                    choices=["q_only", "q_ann", "dqn", "straight_to_goal", "bug2", "random"],
                    help="the controllers to time (default: all six; learned ones with random weights)")
    br.add_argument("--worlds", type=world_spec, nargs="+", default=[(15, 10.0), (2000, 100.0)], metavar="COUNT:SIDE",
                    dest="sizes", help="worlds of COUNT circles on SIDE x SIDE m (default: 15:10 2000:100)")
    br.add_argument("--max-steps", type=positive_int, default=100, help="steps per episode at most (default 100)")
    br.add_argument("--episodes", type=positive_int, default=500, help="episodes per run (default 500)")
    br.add_argument("--repeats", type=positive_int, default=1, help="runs; the medians are printed (default 1)")
    br.add_argument("--seed", type=nonneg_int, default=0, help="the worlds' and the weights' seed (default 0)")
    br.set_defaults(func=cmd_bench_rollouts)


def _bench_replay_parser(bench) -> None:
    """``qann bench replay``: greedy rollouts with the cycle replay on and off."""
    bz = bench.add_parser("replay", help="greedy rollouts with the cycle replay on and off")
    bz.add_argument("--tables", type=positive_int, default=3, help="random greedy Q-tables to time (default 3)")
    bz.add_argument("--repeats", type=positive_int, default=3, help="runs; the medians are printed (default 3)")
    bz.add_argument("--max-steps", type=positive_int, default=500, help="steps per episode at most (default 500)")
    bz.add_argument("--seed", type=nonneg_int, default=0, help="the tables' seed (default 0)")
    bz.set_defaults(func=cmd_bench_replay)


def _bench_planner_parser(bench) -> None:
    """``qann bench planner``: planner time and memory against the number of obstacles."""
    bp = bench.add_parser("planner", help="planner time and memory against the number of obstacles")
    bp.add_argument("--sizes", type=positive_int, nargs="+", default=[15, 100, 500, 2000], metavar="N",
                    help="obstacle counts, each on a 100 x 100 m world (default: 15 100 500 2000)")
    bp.add_argument("--repeats", type=positive_int, default=3, help="runs; the medians are printed (default 3)")
    bp.add_argument("--seed", type=nonneg_int, default=0, help="the worlds' seed (default 0)")
    bp.set_defaults(func=cmd_bench_planner)


def _bench_parser(sub) -> None:
    """``qann bench`` and its benchmarks."""
    bench = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="sub", required=True)
    _bench_env_parser(bench)
    _bench_qlearn_parser(bench)
    _bench_ann_parser(bench)
    _bench_rollouts_parser(bench)
    _bench_replay_parser(bench)
    _bench_planner_parser(bench)


def _evaluate_parser(sub) -> None:
    """``qann evaluate``: every method on any world files."""
    ev = sub.add_parser("evaluate", help="evaluate the methods on any world files")
    ev.add_argument("--worlds", nargs="+", required=True, help="world files or folders of *.json")
    ev.add_argument("--methods", help="comma-separated methods (default: evaluate.methods): built-in names, "
                                      "installed plug-ins' names (entry point group qann_pipeline.methods), or "
                                      "module:function, a factory (env_cfg, eval_cfg) -> Controller of your own "
                                      "code, imported on this command's word (docs/methods.md)")
    ev.add_argument("--models", help="folder with the learned methods' files, named as in conf/paths "
                                     "(default: the pipeline's own)")
    ev.add_argument("--sb3", action="append", metavar="ZIP",
                    help="an SB3 MlpPolicy model saved elsewhere (model.save), trained on qann/PioneerNav-v0's "
                         "observations; read without unpickling; repeat for several")
    ev.add_argument("--algo", choices=["ppo", "a2c", "dqn", "qrdqn"], default="ppo",
                    help="the --sb3 models' algorithm (default ppo)")
    ev.add_argument("--activation", choices=["tanh", "relu"],
                    help="the --sb3 policies' activation (default: SB3's for --algo: tanh for ppo and a2c, relu "
                         "for dqn)")
    ev.add_argument("--trust-pickle", action="store_true",
                    help="load the --sb3 zips with SB3's own load(), which unpickles them (runs any code they "
                         "hold): for a policy the weights-only reader cannot rebuild (not an MlpPolicy, another "
                         "activation function); never a config key")
    ev.add_argument("--out", required=True, help="folder for the episodes, trajectories and summary files")
    ev.add_argument("--on-invalid", choices=["skip", "refuse"], help="invalid world files: skip them (default) "
                                                                      "or refuse to run")
    ev.add_argument("--perturb", action="append", metavar="SPEC",
                    help="also run under a sensor perturbation: noise=<m>, dropout=<probability> or both "
                         "(noise=0.05,dropout=0.1); repeat for several")
    ev.add_argument("--params", help="params file the env, the methods and the evaluation are read from (default ./params.yaml)")
    ev.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    ev.set_defaults(func=cmd_evaluate)


def _sweep_parser(sub) -> None:
    """``qann sweep``: listed for ``qann --help`` only (:func:`main` hands its arguments to Hydra)."""
    sw = sub.add_parser("sweep", help="Hydra multirun of the whole pipeline (qann sweep -m key=v1,v2 ...)",
                        add_help=False)
    sw.add_argument("hydra_args", nargs=argparse.REMAINDER, help="Hydra's arguments: -m and overrides")
    sw.set_defaults(func=None)


def _sweep_report_parser(sub) -> None:
    """``qann sweep-report``: a multirun's jobs as one table and figures."""
    sr = sub.add_parser("sweep-report", help="gather a multirun folder into a table and figures")
    sr.add_argument("dir", help="the multirun folder (multirun/<date>/<time>)")
    sr.add_argument("--out", help="where to write (default: the folder itself)")
    sr.add_argument("--best", metavar="COLUMN", help="the column whose highest row is the best point (default: "
                    "the jobs' sweep.objective, else q_ann_retrained.spl)")
    sr.add_argument("--sort", metavar="COLUMN", help="the table's rows in descending order of this column, "
                                                     "e.g. q_ann_retrained.success_rate")
    sr.set_defaults(func=cmd_sweep_report)


def _power_parser(sub) -> None:
    """``qann power``: the seeds that decide the claims, from the pilot run."""
    pw = sub.add_parser("power", help="seeds that decide the claims, from the pilot run (study=pilot)")
    pw.add_argument("job", help="the pilot's job folder (multirun/studies/pilot/0)")
    pw.add_argument("--test-worlds", type=positive_int, default=100, help="test worlds the verdicts run on")
    pw.add_argument("--out", help="folder for pilot.json and README.md (reports/studies/power)")
    pw.add_argument("--conf", help="write the figures as a config file (conf/power/default.yaml)")
    pw.set_defaults(func=cmd_power)


def _replication_parser(sub) -> None:
    """``qann replication``: the verdicts of two runs on disjoint seed sets."""
    rp = sub.add_parser("replication", help="the verdicts of two runs on disjoint seed sets, side by side")
    rp.add_argument("a", help="a folder where `dvc repro` ran (its reports/), e.g. the repository")
    rp.add_argument("b", help="the same on another seed set (a clone run with -S 'seeds=[10,...,14]')")
    rp.add_argument("--out", help="folder for verdicts.json and README.md (reports/studies/replication)")
    rp.set_defaults(func=cmd_replication)


def _sweep_best_parser(sub) -> None:
    """``qann sweep-best``: a sweep's best point as a config file."""
    sb = sub.add_parser("sweep-best", help="a sweep's best point as a config file (conf/tuned/)")
    sb.add_argument("dir", help="the multirun folder of a study")
    sb.add_argument("--out", required=True, help="the config file to write, e.g. conf/tuned/qann.yaml")
    sb.add_argument("--objective", metavar="COLUMN", help="the column to maximise (default: Optuna's best, "
                    "else the jobs' sweep.objective)")
    sb.set_defaults(func=cmd_sweep_best)


def _params_parser(sub) -> None:
    """``qann params``: compose params.yaml from conf/ (or check it)."""
    pa = sub.add_parser("params", help="compose params.yaml from conf/ (what DVC does on `dvc exp run`)")
    pa.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env.max_steps=300")
    pa.add_argument("--config-dir", default="conf", help="the Hydra config folder (default conf)")
    pa.add_argument("--out", default="params.yaml", help="the file to write or check (default params.yaml)")
    pa.add_argument("--check", action="store_true", help="exit 1 if the file differs from a fresh composition")
    pa.set_defaults(func=cmd_params)


def _cache_parser(sub) -> None:
    """``qann cache verify|prune``: check a stage cache's entries; trim it by age or size."""
    ca = sub.add_parser("cache", help="check and trim a sweep's stage cache").add_subparsers(dest="sub", required=True)
    cv = ca.add_parser("verify", help="check every entry against its checksums (exit 1 if one is bad)")
    cv.add_argument("dir", help="the stage cache folder (sweep.cache, e.g. multirun/stage_cache)")
    cv.add_argument("--drop", action="store_true", help="remove the bad entries (a job recomputes them)")
    cv.set_defaults(func=cmd_cache_verify)
    cp = ca.add_parser("prune", help="remove entries unused for a while, or the oldest beyond a size")
    cp.add_argument("dir", help="the stage cache folder")
    cp.add_argument("--unused-days", type=nonneg_float, help="remove entries not used for this many days")
    cp.add_argument("--max-size", type=nonneg_float, metavar="GB",
                    help="then remove the least recently used entries until the cache holds at most this")
    cp.set_defaults(func=cmd_cache_prune)


def build_parser() -> argparse.ArgumentParser:
    """The ``qann`` parser: one subcommand per builder below, in the order ``qann --help`` lists them."""
    from . import __version__

    p = _Parser(prog="qann", description="Q-ANN path planning pipeline")
    p.add_argument("--version", action="version", version=f"qann-pipeline {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    _world_parser(sub)
    _bench_parser(sub)
    _evaluate_parser(sub)
    _sweep_parser(sub)
    _sweep_report_parser(sub)
    _power_parser(sub)
    _replication_parser(sub)
    _sweep_best_parser(sub)
    _params_parser(sub)
    _cache_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["sweep"]:  # everything after `sweep` belongs to Hydra
        from .sweeps.sweep import hydra_sweep

        rest = argv[1:]
        config_dir = "conf"
        if rest[:1] == ["--config-dir"] and len(rest) > 1:
            config_dir, rest = rest[1], rest[2:]
        return hydra_sweep(rest, config_dir)
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except QannError as exc:
        import os

        if os.environ.get("HYDRA_FULL_ERROR") == "1":  # the traceback, as Hydra's entries show it
            raise
        print(f"{'config error' if isinstance(exc, ConfigError) else 'error'}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the file system refused a write (read-only, full, no permission)
        if exc.filename is None:
            raise
        print(f"error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
