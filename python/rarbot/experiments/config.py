"""The typed configuration of one experiment (training/configs/experiments/<name>.yaml).

A file holds the full run; its optional `quick:` block overrides keys for `--quick` (a first look
in minutes). Unknown keys, wrong types and unknown methods are refused naming the file and the
field, before anything runs."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import yaml

EXPERIMENTS = ("general-objects", "data-scaling", "replay-vs-policy", "retrieval-backbones")
# rar: retrieval, alignment, replay (the paper's method); replay-oracle: alignment + replay of
# the task's own demonstration, no retrieval (Table I, "after manually selecting the task");
# bc, vinn, bc-guapo: the paper's baselines (Sec. IV-A, docs/baselines.md).
METHODS = ("rar", "replay-oracle", "bc", "vinn", "bc-guapo")
CONFIG_DIR = Path("training/configs/experiments")


@dataclass
class ExperimentConfig:
    name: str
    # Training objects: "split:train" or object names. Test objects: "protocol" (the paper's 35
    # objects), "split:NAME" or names. replay-vs-policy takes its own per task (tasks below).
    train_objects: list[str] | str = "split:train"
    test_objects: list[str] | str = "protocol"
    methods: list[str] = field(default_factory=lambda: ["rar", "bc", "vinn", "bc-guapo"])
    demos_per_object: list[int] = field(default_factory=lambda: [1])
    observations: int = 1000  # autonomous observations per demonstration (Algorithm 1's I)
    episodes: int = 10  # per test object
    seeds: list[int] = field(default_factory=lambda: [0])  # collection + training + episodes
    vinn_k: list[int] = field(default_factory=lambda: [5])
    max_policy_steps: int = 400
    encoder: str = "imagenet_effnet_lite0"
    align_config: str = "training/configs/align_demo.yaml"
    bc_config: str = "training/configs/bc_compact.yaml"
    guapo_config: str = "training/configs/guapo_compact.yaml"
    # replay-vs-policy: the paper's Table I tasks, each a catalog class (see its module)
    tasks: list[str] = field(default_factory=list)
    # replay-vs-policy: true, each task's memory and models from its training object alone (the
    # paper's "each task in isolation"); false, one memory and models over every task's training
    # object, the task then chosen by the oracle goal (BC-GUAPO's aligner sees the one object
    # in the scene)
    isolation: bool = True
    # retrieval-backbones: encoders compared and query observations per unseen object
    encoders: list[str] = field(default_factory=list)
    query_observations: int = 100
    workers: int = 2
    source: str = "<ExperimentConfig>"

    @classmethod
    def load(cls, path: str | Path, quick: bool = False) -> ExperimentConfig:
        path = Path(path)
        try:
            raw = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"{path}: experiment config not found") from None
        except yaml.YAMLError as e:
            raise ValueError(f"{path}: not valid YAML: {e}") from None
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: expected a mapping of config fields at the top level")
        quick_block = raw.pop("quick", None) or {}
        if not isinstance(quick_block, dict):
            raise ValueError(f"{path}: field 'quick': expected a mapping of overrides")
        if quick:
            raw.update(quick_block)
        return cls.from_dict(raw, source=str(path))

    @classmethod
    def from_dict(cls, raw: dict, source: str = "<dict>") -> ExperimentConfig:
        known = {f.name: f for f in dataclasses.fields(cls) if f.name != "source"}
        unknown = sorted(set(raw) - set(known))
        if unknown:
            raise ValueError(
                f"{source}: unknown field(s) {unknown}; expected some of {sorted(known)}"
            )
        if "name" not in raw:
            raise ValueError(f"{source}: field 'name': required, one of {EXPERIMENTS}")
        cfg = cls(**raw, source=source)
        return cfg.validate()

    def validate(self) -> ExperimentConfig:
        src = self.source

        def fail(name: str, expected: str) -> None:
            raise ValueError(
                f"{src}: field '{name}': expected {expected}, got {getattr(self, name)!r}"
            )

        if self.name not in EXPERIMENTS:
            fail("name", f"one of {EXPERIMENTS}")
        for name in ("train_objects", "test_objects"):
            v = getattr(self, name)
            if not (
                isinstance(v, str) or (isinstance(v, list) and all(isinstance(x, str) for x in v))
            ):
                fail(name, '"split:NAME", "protocol" or a list of object names')
        if not isinstance(self.methods, list) or any(m not in METHODS for m in self.methods):
            fail("methods", f"a list of {METHODS}")
        for name in ("demos_per_object", "seeds", "vinn_k"):
            v = getattr(self, name)
            if not isinstance(v, list) or not v or any(not isinstance(x, int) for x in v):
                fail(name, "a non-empty list of integers")
        if any(n < 1 for n in self.demos_per_object):
            fail("demos_per_object", "integers >= 1")
        if any(k < 1 for k in self.vinn_k):
            fail("vinn_k", "integers >= 1")
        for name in (
            "observations",
            "episodes",
            "max_policy_steps",
            "workers",
            "query_observations",
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                fail(name, "an integer >= 1")
        if not isinstance(self.isolation, bool):
            fail("isolation", "true or false")
        for name in ("tasks", "encoders"):
            v = getattr(self, name)
            if not isinstance(v, list) or any(not isinstance(x, str) for x in v):
                fail(name, "a list of strings")
        return self

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("source")
        return d

    def hash(self) -> str:
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:12]


def config_path(name: str) -> Path:
    return CONFIG_DIR / f"{name.replace('-', '_')}.yaml"
