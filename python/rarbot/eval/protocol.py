"""The paper's evaluation protocol (Sec. IV) on the simulated catalog: every object of the chosen
split(s), N episodes each from reproducible placements, run by the C++ runtime."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from rarbot import _core
from rarbot import constants as C
from rarbot.runtime import RuntimeSettings, load_runtime

_POLICY_RUN = _core.PolicyRunConfig()  # the C++ defaults (rarbot.runtime needs _core anyway)
_NEEDS = {  # method: (align_model, encoder_model, policy_model); None: optional
    C.EVAL_METHOD_RAR: (True, True, False),
    C.EVAL_METHOD_VINN: (False, True, False),
    C.EVAL_METHOD_BC: (False, False, True),
    C.EVAL_METHOD_BC_GUAPO: (True, None, True),
}


@dataclass
class EvalConfig:
    """One protocol run of a method.

    method: "rar" (retrieval, alignment, replay: align_model + encoder_model), "vinn"
    (encoder_model; the buffer's frame features), "bc" (policy_model, rarbot train-bc's export) or
    "bc-guapo" (align_model, a non-goal-conditioned aligner, + policy_model, rarbot train-guapo's
    exports; encoder_model optional and unused by the episode). A model the method would leave
    unused is refused.

    goal (rar only): "retrieved" (the runtime retrieves, Algorithm 2) or "oracle": each object's
    goal is the memory demo of the same object when the memory holds one, else the memory's
    first demo of the same task (the runtime's goal_demo; no retrieval), so the alignment and
    replay are judged without retrieval's mistakes.
    """

    buffer: Path
    align_model: Path | None = None
    encoder_model: Path | None = None
    method: str = C.EVAL_METHOD_RAR
    policy_model: Path | None = None
    vinn_k: int = 5  # VinnConfig's k (the paper sweeps it)
    goal: str = C.EVAL_GOAL_RETRIEVED
    # a policy's steps per episode (vinn, bc; bc-guapo's after its alignment): PolicyRunConfig's
    max_policy_steps: int = _POLICY_RUN.max_steps
    split: str = C.SPLIT_ALL
    objects: list[str] = field(default_factory=list)  # explicit names override split
    episodes: int = C.EVAL_EPISODES_PER_OBJECT
    seed: int = 0
    catalog_seed: int = 0
    # None: the C++ defaults, SimRobotConfig().workspace_margin and JudgedEpisodeOptions'
    # settle_s (physics after a completed episode before the task is judged)
    workspace_margin: float | None = None
    settle_s: float | None = None
    runtime: RuntimeSettings = field(default_factory=RuntimeSettings)

    def validate(self) -> None:
        if self.method not in C.EVAL_METHODS:
            raise ValueError(
                f"EvalConfig.method: expected one of {C.EVAL_METHODS}, got {self.method!r}"
            )
        if self.goal not in C.EVAL_GOALS:
            raise ValueError(f"EvalConfig.goal: expected one of {C.EVAL_GOALS}, got {self.goal!r}")
        if self.goal == C.EVAL_GOAL_ORACLE and self.method != C.EVAL_METHOD_RAR:
            raise ValueError(
                f"EvalConfig.goal = {self.goal!r}: method {self.method!r} aligns to no retrieved "
                f"goal (expected {C.EVAL_GOAL_RETRIEVED!r}, or method {C.EVAL_METHOD_RAR!r})"
            )
        fields = ("align_model", "encoder_model", "policy_model")
        for name, needed in zip(fields, _NEEDS[self.method], strict=True):
            given = getattr(self, name) is not None
            if needed and not given:
                raise ValueError(f"EvalConfig.{name}: method {self.method!r} needs one (got None)")
            if needed is False and given:
                raise ValueError(
                    f"EvalConfig.{name} = {getattr(self, name)}: method {self.method!r} uses "
                    "none (expected None)"
                )
        if self.split != C.SPLIT_ALL and self.split not in C.SPLITS:
            raise ValueError(
                f"EvalConfig.split: expected one of {(C.SPLIT_ALL, *C.SPLITS)}, got {self.split!r}"
            )
        if self.episodes < 1:
            raise ValueError(f"EvalConfig.episodes: expected >= 1, got {self.episodes}")
        if self.vinn_k < 1:
            raise ValueError(f"EvalConfig.vinn_k: expected >= 1, got {self.vinn_k}")
        if self.max_policy_steps < 1:
            raise ValueError(
                f"EvalConfig.max_policy_steps: expected >= 1, got {self.max_policy_steps}"
            )
        if self.objects:  # before any model loads: a wrong name or spec is a message
            from rarbot.sim.catalog import resolve_objects

            try:
                resolve_objects(self.objects, self.catalog_seed)
            except RuntimeError as exc:  # a wrong spec (its file and field)
                raise ValueError(f"EvalConfig.objects: {exc}") from None


def episode_seed(base: int, index: int) -> int:
    """The scene seed of the run's `index`-th episode: rarbot-deploy's C++ EpisodeSeed."""
    return _core.episode_seed(base, index)


def select_objects(catalog, split: str, names: list[str], catalog_seed: int = 0):
    """`names` (catalog names, spec files, directories: rarbot.sim.catalog.resolve_objects) when
    given, else the catalog's `split`."""
    if names:
        from rarbot.sim.catalog import resolve_objects

        return resolve_objects(names, catalog_seed)
    if split == C.SPLIT_ALL:
        return list(catalog.objects())
    return list(catalog.split(split))


def oracle_goal(spec, demos: list[dict]) -> str:
    """The oracle goal of `spec` (EvalConfig.goal "oracle"): the memory's demo of the same object
    if it holds one, else its first demo of the same task. ValueError when there is neither."""
    for d in demos:
        if d["object"] == spec.name:
            return d["name"]
    for d in demos:
        if d["task"] == spec.task:
            return d["name"]
    raise ValueError(
        f"oracle goal for {spec.name}: the memory holds no demo of it nor of its task "
        f"{spec.task!r} (tasks there: {sorted({d['task'] for d in demos})})"
    )


def _policy(config: EvalConfig, method: str):
    """The TorchScript policy of config.policy_model, refused unless its policy.method is `method`."""
    policy = _core.load_torch_policy(config.policy_model, config.runtime.intra_op_threads)
    if policy.method != method:
        raise ValueError(
            f"{Path(config.policy_model) / C.MODEL_MANIFEST_NAME}: field 'policy.method': "
            f"expected {method!r} for EvalConfig.method {config.method!r}, got {policy.method!r}"
        )
    return policy


def _policy_run_config(config: EvalConfig):
    run = _core.PolicyRunConfig()
    run.max_steps = config.max_policy_steps
    run.handle_sigint = config.runtime.handle_sigint
    return run


def make_episode_runner(config: EvalConfig):
    """(run(robot, index, seed, spec) -> record, goal_of(spec) -> demo name or "") for the method:
    the Runtime for rar and bc-guapo, a PolicyRunner for vinn and bc."""
    core = config.runtime.to_core()
    if config.method in (C.EVAL_METHOD_RAR, C.EVAL_METHOD_BC_GUAPO):
        runtime = load_runtime(
            config.buffer, config.align_model, config.encoder_model, config.runtime
        )
        runtime.check_catalog_seed(config.catalog_seed)  # the scenes come from this catalog
        manifest = Path(config.align_model) / C.MODEL_MANIFEST_NAME
        if config.method == C.EVAL_METHOD_RAR and not runtime.goal_conditioned:
            raise ValueError(
                f"{manifest}: field 'goal_conditioned': false, but method 'rar' aligns to the "
                "retrieved bottleneck (expected true; a non-goal aligner is for 'bc-guapo')"
            )
        if config.method == C.EVAL_METHOD_BC_GUAPO:
            if runtime.goal_conditioned:
                raise ValueError(
                    f"{manifest}: field 'goal_conditioned': true (or absent), but method "
                    "'bc-guapo' aligns without a goal (expected false: train-guapo's align/)"
                )
            policy = _policy(config, C.EVAL_METHOD_BC_GUAPO)
            runtime.set_interaction_policy(policy, _policy_run_config(config))
        demos = list(runtime.demos)

        def goal_of(spec) -> str:
            return oracle_goal(spec, demos) if config.goal == C.EVAL_GOAL_ORACLE else ""

        def run(robot, index, seed, spec):
            return runtime.run_judged_episode(
                robot, index, seed, settle_s=config.settle_s, goal_demo=goal_of(spec)
            )

        return run, goal_of
    if config.method == C.EVAL_METHOD_VINN:
        policy = _core.load_vinn_policy(
            config.buffer,
            config.encoder_model,
            k=config.vinn_k,
            index=core.index,
            intra_op_threads=config.runtime.intra_op_threads,
            demos_per_object=config.runtime.demos_per_object,
        )
    else:
        policy = _policy(config, C.EVAL_METHOD_BC)
    runner = _core.PolicyRunner(policy, _policy_run_config(config), core.safety)

    def run_policy(robot, index, seed, spec):
        return runner.run_judged_episode(robot, index, seed, settle_s=config.settle_s)

    return run_policy, lambda spec: ""


def row_of(record: dict, spec, method: str) -> dict:
    """The protocol's row of one episode record, the same keys for every method: episode,
    object, class, split, task, seed, success, task_detail, outcome, reason, retrieved,
    similarity, iterations, policy_steps, method, goal (the record's extra.goal: retrieved,
    oracle, none; "" for vinn / bc)."""
    return {
        "episode": record["episode"],
        "object": spec.name,
        "class": spec.object_class,
        "split": spec.split,
        "task": spec.task,
        "seed": record["seed"],
        "success": bool(record["extra"]["task_success"]),
        "task_detail": record["extra"]["task_detail"],
        "outcome": record["outcome"],
        "reason": record["reason"],
        "retrieved": record["retrieved"]["object"],
        "similarity": record["retrieved"]["similarity"],
        "iterations": len(record["iterations"]),
        "policy_steps": len(record.get("policy_steps", [])),
        "method": method,
        "goal": record["extra"].get("goal", ""),
    }


def run_object(config: EvalConfig, run, spec, rank: int, on_record=None) -> list[dict]:
    """The episode records of the object at `rank` of the run's object list: episodes
    rank * N .. rank * N + N - 1, scene seeds episode_seed(config.seed, index), whatever process
    runs them. on_record(record) after each; an interrupted episode raises KeyboardInterrupt
    after it is handed over."""
    world = _core.World(spec)
    robot_config = _core.SimRobotConfig()
    if config.workspace_margin is not None:
        robot_config.workspace_margin = config.workspace_margin
    robot = _core.SimRobot(world, config=robot_config)
    records = []
    for e in range(config.episodes):
        index = rank * config.episodes + e
        # C++: the scene reset from the seed, the workspace box from the robot, the catalog's
        # physical task predicate monitored after every command and after a settle period
        # (paper protocol).
        record = run(robot, index, episode_seed(config.seed, index), spec)
        records.append(record)
        if on_record:
            on_record(record)
        if record["outcome"] == "interrupted":
            raise KeyboardInterrupt
    return records


def run_protocol(
    config: EvalConfig,
    records_path: Path | None = None,
    progress: bool = True,
    runner=None,
    *,
    workers: int = 1,
    ray_address: str | None = None,
    resume: bool = False,
) -> list[dict]:
    """Runs every episode of config.method; returns one row per episode (row_of), in episode
    order. With records_path, every episode's record is written there as JSON lines.

    `runner`: make_episode_runner(config)'s result, loaded earlier for a config of the same
    method, memory and models (a worker running many shards loads them once).
    `workers` > 1 or `ray_address`: the objects are shards run by rarbot.eval.parallel (a local
    pool, or Ray: `""` a local Ray, else a cluster's address); each worker loads the memory and
    models once. The records and rows are those of a run in this process (the seeds are the
    episodes').
    `resume` (with records_path): the objects whose episodes are all recorded there by a run of
    the same configuration (rarbot.eval.resume) are not run again; a different configuration
    is refused, naming the field. Without it the file is started afresh."""
    from tqdm import tqdm

    from rarbot.eval import resume as resume_

    config.validate()
    catalog = _core.Catalog.procedural(config.catalog_seed)
    specs = select_objects(catalog, config.split, config.objects, config.catalog_seed)
    done: dict[int, list[dict]] = {}
    if records_path is not None:
        records_path = Path(records_path)
        records_path.parent.mkdir(parents=True, exist_ok=True)
        done = resume_.start(config, records_path, specs, resume)
    todo = [r for r in range(len(specs)) if r not in done]
    records = open(records_path, "a") if records_path is not None else None
    total = len(specs) * config.episodes
    initial = total - len(todo) * config.episodes  # resumed: the episodes already recorded
    bar = tqdm(total=total, initial=initial, unit="ep", disable=not progress)
    got: dict[int, list[dict]] = dict(done)

    def tick(record: dict) -> None:
        ok = bool(record["extra"]["task_success"])
        bar.set_postfix_str(f"{record['object']} {'ok' if ok else record['outcome']}")
        bar.update(1)

    def write(recs: list[dict]) -> None:
        if records is not None:
            resume_.append_lines(records, recs)

    try:
        if todo and ray_address is None and workers <= 1:
            run, _ = runner if runner is not None else make_episode_runner(config)
            for rank in todo:
                # written per episode: an interrupt keeps what ran (a rerun drops a partial
                # object and runs it again)
                got[rank] = run_object(
                    config, run, specs[rank], rank, on_record=lambda r: (write([r]), tick(r))
                )
        elif todo:
            from rarbot.eval.parallel import execute

            key = resume_.fingerprint(config)

            def record(result: tuple[int, list[dict]]) -> None:
                rank, recs = result
                write(recs)
                got[rank] = recs
                for rec in recs:
                    tick(rec)

            shards = [ObjectShard(config, rank, key) for rank in todo]
            execute(shards, run_object_shard, record, workers, ray_address)
    finally:
        bar.close()
        if records:
            records.close()
    return [row_of(rec, specs[rank], config.method) for rank in sorted(got) for rec in got[rank]]


@dataclass(frozen=True)
class ObjectShard:
    """One object's episodes of a protocol run, for a worker (rarbot.eval.parallel)."""

    config: EvalConfig
    rank: int
    key: str  # the run's fingerprint: a worker keeps one loaded runner per key


_WORKER_RUNS: dict[str, tuple] = {}  # this worker's loaded runs: key -> (runner, specs)


def run_object_shard(shard: ObjectShard) -> tuple[int, list[dict]]:
    """A worker's side of ObjectShard: (rank, records); the memory, models and objects are
    loaded once per run and kept for its next shards."""
    loaded = _WORKER_RUNS.get(shard.key)
    if loaded is None:
        cfg = shard.config
        run, _ = make_episode_runner(cfg)
        catalog = _core.Catalog.procedural(cfg.catalog_seed)
        specs = select_objects(catalog, cfg.split, cfg.objects, cfg.catalog_seed)
        loaded = _WORKER_RUNS[shard.key] = (run, specs)
    run, specs = loaded
    return shard.rank, run_object(shard.config, run, specs[shard.rank], shard.rank)
