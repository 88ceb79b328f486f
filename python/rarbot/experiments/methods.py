"""Every method of an experiment as runnable variants: the memory collected for its training
objects and demonstrations per object, and the models each method learns from it (trained once,
shared through Artefacts)."""

from __future__ import annotations

from rarbot.experiments.artefacts import Artefacts, MemorySpec
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import Variant


def method_variants(
    cfg: ExperimentConfig,
    art: Artefacts,
    train_objects: list[str],
    test_objects: list[str],
    demos: int,
    seed: int,
    methods: list[str] | None = None,
    task: str = "",
    label_suffix: str = "",
) -> list[Variant]:
    methods = methods if methods is not None else cfg.methods
    buffer = art.memory(MemorySpec(tuple(train_objects), demos, cfg.observations, seed))
    common = dict(
        demos=demos,
        seed=seed,
        buffer=str(buffer),
        task=task,
        objects=tuple(test_objects),
        episodes=cfg.episodes,
        max_policy_steps=cfg.max_policy_steps,
    )
    needs_encoder = {"rar", "replay-oracle", "vinn"} & set(methods)
    encoder = str(art.encoder(cfg.encoder)) if needs_encoder else ""
    if needs_encoder:
        # VINN retrieves over the demonstrations' frames; the method only over observations.
        art.features(buffer, cfg.encoder, frames="vinn" in methods)
    out: list[Variant] = []
    for m in methods:
        label = m + label_suffix
        if m in ("rar", "replay-oracle"):
            align = str(art.aligner(buffer, cfg.align_config))
            out.append(Variant(label, m, align_model=align, encoder_model=encoder, **common))
        elif m == "bc":
            out.append(Variant(label, m, policy_model=str(art.bc(buffer, cfg.bc_config)), **common))
        elif m == "vinn":
            for k in cfg.vinn_k:
                name = label if len(cfg.vinn_k) == 1 else f"{label} (k={k})"
                out.append(Variant(name, m, encoder_model=encoder, vinn_k=k, **common))
        elif m == "bc-guapo":
            align, policy = art.guapo(buffer, cfg.guapo_config)
            out.append(
                Variant(label, m, align_model=str(align), policy_model=str(policy), **common)
            )
        else:  # ExperimentConfig.validate refuses it first
            raise ValueError(f"{cfg.source}: field 'methods': unknown method {m!r}")
    return out


def resolve_objects(spec: list[str] | str, catalog_seed: int = 0) -> list[str]:
    """'protocol' (the paper's 35 objects), 'split:NAME' / 'split:all', or a list of catalog
    names, user spec files and directories of them (each directory as its spec files: one item
    per object, since experiments shard by object), checked by loading them."""
    from rarbot.demo import paper_protocol
    from rarbot.sim.catalog import catalog_objects, expand_object_items, resolve_objects

    objects = catalog_objects(catalog_seed)
    if isinstance(spec, list):
        items = expand_object_items(spec)
        resolve_objects(items, catalog_seed)  # unknown names and wrong specs fail here
        return items
    if spec == "protocol":
        return paper_protocol(objects)
    if spec.startswith("split:"):
        split = spec.split(":", 1)[1]
        splits = ("train", "intra", "inter") if split == "all" else (split,)
        return [o.name for sp in splits for o in objects if o.split == sp]
    raise ValueError(f"objects {spec!r}: expected 'protocol', 'split:NAME' or a list of names")
