"""The method end to end on a served arm, as a user runs it, once on the FR3 scene and once on
rarbot's own simulated arm, with the same verbs, sizes and seeds:

    python -m rarbot.robots.franka.journey --out out/franka_journey [--arm franka sim]

Per training object: the arm is started (franka: `rarbot robot franka-sim --object NAME` +
`rarbot robot serve --driver franka --camera sim`; sim: `rarbot robot serve --driver sim
--object NAME`, child processes on loopback), put at the taught placement (SimControl.Reset),
taught by the scripted hand (`rarbot teach --hand scripted`: SimControl.Hand), replayed and
judged (`rarbot replay`, which must succeed), put back, and collects by real motion (`rarbot
collect --robot grpc://`). Then `rarbot train-align`, `export-encoder`, `extract-features`
on that arm's memory, and per test object `rarbot deploy --robot grpc://` (episodes reset from
their seeds and judged by the arm's episode control). The FR3 scene places the object for a
seed where rarbot's simulator does (--placement-seeds), so both arms see the same placements.

Stages whose outputs exist are skipped (--force redoes them): a run cut short resumes. The
children are killed on every exit. Results: OUT/results.json and OUT/results.md (success per
object on each arm) and OUT/timings.json (seconds per stage)."""

from __future__ import annotations

import argparse
import json
import os
import random
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

ARMS = ("franka", "sim")
TRAIN = ("can_train_0", "box_train_0")
TEST = ("can_train_0", "box_train_0", "can_intra_0", "box_intra_0")
START_TIMEOUT_S = 180.0  # a loaded machine (2 cores shared with builds) starts slowly
PY = [sys.executable, "-m", "rarbot.cli"]
SCENE_NICE = -5
TRAINED = ("memory", "align_model", "encoder_model")  # deploy-only: trained elsewhere
ATTEMPTS = 3  # a stage that loses the arm's connection runs again on a fresh arm


class JourneyError(RuntimeError):
    pass


def episode_seed(base: int, index: int) -> int:
    """rarbot deploy's scene seed of episode `index` (rarbot.eval.protocol.episode_seed; not
    imported: that pulls in the runtime, which this script only runs as a verb)."""
    return base + 1000003 * index


def _loopback_host() -> str:
    # libfranka's ports are fixed (1337, 1338): a random 127.x.y.z keeps two scenes apart.
    rng = random.Random(os.getpid() ^ time.time_ns())
    return f"127.{rng.randint(1, 254)}.{rng.randint(0, 255)}.{rng.randint(1, 254)}"


@contextmanager
def _child(
    argv: list[str], log: Path, ready: str, timeout_s: float = START_TIMEOUT_S, nice: int = 0
):
    """A child process whose output goes to `log`; yields the log line that contains
    `ready`. SIGTERM then SIGKILL on leaving, whatever happened."""
    log.parent.mkdir(parents=True, exist_ok=True)
    out = open(log, "a")

    def lower_nice() -> None:
        try:
            os.nice(nice)
        except OSError:  # not allowed (no root): run at the normal priority
            pass

    proc = subprocess.Popen(
        argv,
        stdout=out,
        stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        start_new_session=True,  # a Ctrl-C of the journey reaches it through us, not twice
        preexec_fn=lower_nice if nice else None,
    )
    start = log.stat().st_size
    try:
        deadline = time.monotonic() + timeout_s
        line = None
        while time.monotonic() < deadline and line is None:
            if proc.poll() is not None:
                raise JourneyError(
                    f"{shlex.join(argv)} exited ({proc.returncode}) before it was ready: "
                    f"{log.read_text()[-1500:]}"
                )
            with open(log) as f:
                f.seek(start)
                line = next((x for x in f.read().splitlines() if ready in x), None)
            time.sleep(0.5)
        if line is None:
            raise JourneyError(
                f"{shlex.join(argv)}: no {ready!r} within {timeout_s:.0f} s (see {log})"
            )
        yield line
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=20)
        out.close()


@contextmanager
def served_arm(
    arm: str, name: str, logs: Path, seeds: list[int], dynamics_factor: float
) -> Iterator[str]:
    """grpc://HOST:PORT of `arm` holding object `name`; its children are gone on leaving."""
    with ExitStack() as stack:
        serve = PY + ["robot", "serve", "--address", "127.0.0.1:0"]
        if arm == "franka":
            host = _loopback_host()
            scene = PY + ["robot", "franka-sim", "--object", name, "--hostname", host]
            scene += ["--camera-port", "0", "--placements", "1"]
            scene += ["--placement-seeds", *map(str, seeds)]
            # franky-sim's 1 kHz loop is Python: on a machine loaded by other work it stalls,
            # and libfranka drops the connection after 1 s without a state packet ("UDP
            # receive: Timeout"). A higher priority (where allowed) keeps it fed.
            line = stack.enter_context(
                _child(
                    scene,
                    logs / f"{name}.scene.log",
                    "rarbot robot franka-sim: robot ",
                    nice=SCENE_NICE,
                )
            )
            camera = line.split("camera ")[1].split(",")[0]
            serve += ["--driver", "franka", "--robot-ip", host, "--camera", "sim"]
            serve += ["--camera-address", camera, "--dynamics-factor", str(dynamics_factor)]
        elif arm == "sim":
            serve += ["--driver", "sim", "--object", name, "--seed", "0"]
        else:
            raise ValueError(f"arm: expected one of {ARMS}, got {arm!r}")
        line = stack.enter_context(_child(serve, logs / f"{name}.serve.log", "listening on "))
        yield "grpc://" + line.split("listening on ", 1)[1].split()[0]


def _reset(url: str, seed: int) -> None:
    import grpc

    from rarbot.robots.proto import robot_pb2 as pb
    from rarbot.robots.proto import robot_pb2_grpc as pb_grpc

    channel = grpc.insecure_channel(url[len("grpc://") :])
    pb_grpc.SimControlStub(channel).Reset(pb.ResetRequest(seed=seed), timeout=300)
    channel.close()


class Journey:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out: Path = args.out
        self.out.mkdir(parents=True, exist_ok=True)
        self.timings_path = self.out / "timings.json"
        self.timings: dict[str, float] = (
            json.loads(self.timings_path.read_text()) if self.timings_path.exists() else {}
        )
        self.seeds = [episode_seed(args.deploy_seed, e) for e in range(args.episodes)]

    def _timed(self, key: str, argv: list[str], done: Path | None, ok=(0,)) -> None:
        if done is not None and done.exists() and not self.args.force:
            print(f"[journey] {key}: done already ({done})", flush=True)
            return
        print(f"\n[journey] {key}: {shlex.join(argv)}", flush=True)
        t0 = time.monotonic()
        rc = subprocess.run(argv).returncode
        seconds = time.monotonic() - t0
        if rc not in ok:
            raise JourneyError(
                f"{key} failed (exit {rc} after {seconds:.0f} s): {shlex.join(argv)}"
            )
        print(f"[journey] {key}: {seconds:.0f} s", flush=True)
        self.timings[key] = round(seconds, 1)
        self.timings_path.write_text(json.dumps(self.timings, indent=1))
        if done is not None:
            done.parent.mkdir(parents=True, exist_ok=True)
            done.touch()

    def memory(self, arm: str) -> None:
        from rarbot.sim.catalog import catalog_objects

        specs = {o.name: o for o in catalog_objects(0)}
        root = self.out / arm
        mem, marks = root / "memory", root / ".done"
        for name in self.args.train:
            spec = specs[name]
            for attempt in range(1, ATTEMPTS + 1):
                if (marks / f"collect-{name}").exists() and not self.args.force:
                    print(f"[journey] {arm} {name}: taught and collected already", flush=True)
                    break
                try:
                    self._teach_and_collect(arm, spec, root, mem, marks)
                    break
                except JourneyError as exc:
                    if attempt == ATTEMPTS:
                        raise
                    print(f"[journey] {exc}\n[journey] again on a fresh arm", flush=True)

    def _teach_and_collect(self, arm: str, spec, root: Path, mem: Path, marks: Path) -> None:
        name = spec.name
        t0 = time.monotonic()
        with served_arm(arm, name, root / "logs", [0], self.args.dynamics_factor) as url:
            self.timings[f"{arm}/{name}/start"] = round(time.monotonic() - t0, 1)
            if not (marks / f"taught-{name}").exists() or self.args.force:
                _reset(url, 0)
                teach = ["teach", "--robot", url, "--memory", str(mem), "--name", name]
                teach += ["--task", spec.task, "--class", spec.object_class, "--split", spec.split]
                teach += ["--symmetry", str(spec.rotational_symmetry), "--hand", "scripted"]
                teach += ["--replace", "--reset-seed", "0"]
                teach += ["--plot", str(root / f"teach_{name}.png")]
                teach += ["--json", str(root / f"teach_{name}.json")]
                self._timed(f"{arm}/{name}/teach", PY + teach, None)
                replay = ["replay", "--robot", url, "--memory", str(mem), "--demo", name]
                replay += ["--reset-seed", "0", "--json", str(root / f"replay_{name}.json")]
                self._timed(f"{arm}/{name}/replay", PY + replay, marks / f"taught-{name}")
            _reset(url, 0)  # the object back where it was taught
            collect = ["collect", "--robot", url, "--memory", str(mem), "--demo", name]
            collect += ["--observations", str(self.args.observations), "--seed", "0"]
            collect += ["--check-every", str(self.args.check_every), "--resume"]
            collect += ["--json", str(root / f"collect_{name}.json")]
            self._timed(f"{arm}/{name}/collect", PY + collect, marks / f"collect-{name}")

    def models(self, arm: str) -> tuple[Path, Path, Path]:
        root = self.out / arm
        mem, marks = root / "memory", root / ".done"
        align, enc = root / "models" / "align", root / "models" / "encoder"
        train = ["train-align", "--buffer", str(mem), "--config", self.args.align_config]
        train += ["--out", str(align)]
        self._timed(f"{arm}/train-align", PY + train, marks / "train-align")
        export = ["export-encoder", "--encoder", self.args.encoder, "--out", str(enc)]
        self._timed(f"{arm}/export-encoder", PY + export, marks / "export-encoder")
        extract = ["extract-features", "--buffer", str(mem), "--encoder", self.args.encoder]
        self._timed(f"{arm}/extract-features", PY + extract, marks / "extract-features")
        return mem, align, enc

    def deploy(self, arm: str, mem: Path, align: Path, enc: Path) -> dict[str, dict]:
        root = self.out / arm
        results: dict[str, dict] = {}
        for name in self.args.test:
            out = root / "deploy" / f"{name}.json"
            out.parent.mkdir(parents=True, exist_ok=True)
            for attempt in range(1, ATTEMPTS + 1):
                if out.exists() and not self.args.force:
                    break
                try:
                    with served_arm(
                        arm, name, root / "logs", self.seeds, self.args.dynamics_factor
                    ) as url:
                        deploy = ["deploy", "--robot", url, "--buffer", str(mem)]
                        deploy += ["--align-model", str(align), "--encoder-model", str(enc)]
                        deploy += ["--episodes", str(self.args.episodes)]
                        deploy += ["--seed", str(self.args.deploy_seed), "--out", str(out)]
                        deploy += ["--records", str(root / "deploy" / f"{name}.jsonl")]
                        self._timed(f"{arm}/{name}/deploy", PY + deploy, None)
                except JourneyError as exc:
                    if attempt == ATTEMPTS:
                        raise
                    print(f"[journey] {exc}\n[journey] again on a fresh arm", flush=True)
            results[name] = json.loads(out.read_text())
        return results

    def trained(self) -> tuple[Path, Path, Path] | None:
        a = self.args
        return (a.memory, a.align_model, a.encoder_model) if a.memory is not None else None

    def run(self) -> dict:
        summary: dict[str, dict] = {}
        for arm in self.args.arm:
            trained = self.trained()
            if trained is None:
                self.memory(arm)
            mem, align, enc = trained or self.models(arm)
            docs = self.deploy(arm, mem, align, enc)
            summary[arm] = {
                name: {
                    "successes": sum(bool(e["success"]) for e in d["episodes"]),
                    "episodes": len(d["episodes"]),
                    "outcomes": [e.get("outcome", "") for e in d["episodes"]],
                    "retrieved": [e.get("retrieved", "") for e in d["episodes"]],
                    "details": [e.get("task_detail", "") for e in d["episodes"]],
                }
                for name, d in docs.items()
            }
            # The sum of the stages' seconds (over resumed runs too), not this run's wall time.
            stages = [
                v for k, v in self.timings.items() if k.startswith(f"{arm}/") and "total" not in k
            ]
            self.timings[f"{arm}/total"] = round(sum(stages), 1)
            self.timings_path.write_text(json.dumps(self.timings, indent=1))
        command = shlex.join(["python", "-m", "rarbot.robots.franka.journey", *sys.argv[1:]])
        doc = {"command": command, "seeds": self.seeds, "arms": summary}
        if self.trained() is not None:
            doc["trained"] = {k: str(v) for k, v in zip(TRAINED, self.trained(), strict=True)}
        (self.out / "results.json").write_text(json.dumps(doc, indent=1))
        table = results_table(summary, self.args.test)
        (self.out / "results.md").write_text(table + "\n")
        print("\n" + table, flush=True)
        return doc


def results_table(summary: dict[str, dict], objects: list[str]) -> str:
    arms = list(summary)
    rows = ["| object | " + " | ".join(arms) + " |", "|---|" + "---|" * len(arms)]
    for name in objects:
        cells = []
        for arm in arms:
            r = summary[arm].get(name)
            cells.append(f"{r['successes']}/{r['episodes']}" if r else "-")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    totals = []
    for arm in arms:
        s = sum(r["successes"] for r in summary[arm].values())
        n = sum(r["episodes"] for r in summary[arm].values())
        totals.append(f"{s}/{n}")
    rows.append("| all | " + " | ".join(totals) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/franka_journey"))
    p.add_argument("--arm", nargs="+", choices=ARMS, default=list(ARMS))
    p.add_argument("--train", nargs="+", default=list(TRAIN), help="taught objects")
    p.add_argument("--test", nargs="+", default=list(TEST), help="deployed on")
    p.add_argument("--observations", type=int, default=100, help="collected per taught object")
    p.add_argument("--check-every", type=int, default=250, help="collect's object check period")
    p.add_argument("--episodes", type=int, default=5, help="per test object")
    p.add_argument("--deploy-seed", type=int, default=1000, help="base seed of the episodes")
    p.add_argument("--align-config", default="training/configs/align_demo_quick.yaml")
    p.add_argument("--encoder", default="imagenet_effnet_lite0")
    p.add_argument(
        "--dynamics-factor",
        type=float,
        default=0.4,
        help="franka: the served driver's blocking-move speed (a real arm starts at 0.05-0.15; "
        "franky-sim at 0.15 makes collection 3x slower)",
    )
    p.add_argument("--force", action="store_true", help="redo stages whose outputs exist")
    trained = p.add_argument_group(
        "trained elsewhere",
        "deploy this memory and these models on every arm instead of teaching, collecting "
        "and training on each (all three, or none)",
    )
    for name in TRAINED:
        trained.add_argument("--" + name.replace("_", "-"), type=Path)
    args = p.parse_args(argv)
    if args.observations < 1 or args.episodes < 1:
        p.error("--observations and --episodes: expected >= 1")
    given = [n for n in TRAINED if getattr(args, n) is not None]
    if given and len(given) != len(TRAINED):
        missing = ", ".join("--" + n.replace("_", "-") for n in TRAINED if n not in given)
        p.error(f"a memory and models trained elsewhere: {missing} missing (give all three)")
    for n in given:
        if not getattr(args, n).exists():
            p.error(f"--{n.replace('_', '-')} {getattr(args, n)}: no such file or directory")

    # SIGTERM ends the journey like Ctrl-C, so the children's context managers kill them.
    def on_term(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    try:
        Journey(args).run()
    except JourneyError as exc:
        print(f"[journey] {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("[journey] interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
