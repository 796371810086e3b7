"""A controller's imperfect identification, as a transform of the scenario before the core
checks it (:mod:`master.cosim.kinds`, entry point ``identification`` of the group
``master.cosim.transforms``).

A component that says::

    identification: {level: classical, of: plant, distribution: normal, seed: 7}

gets, as explicit parameters, the model parameters of the component ``of`` (its scenario
values, else its declared start values) perturbed as the paper's identification errors
(:func:`orthoglide.params.perturbed`, sizes :data:`orthoglide.params.IDENTIFICATION_LEVELS`),
with a seed derived from the scenario's and the component's name unless one is given. The
``identification`` key is taken out; the core then checks the values as any parameters.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import ValidationError

from master.cosim.messages import close
from master.cosim.scenario import Seed, Strict, component_seed, component_variables, \
    validation_problems


class IdentificationSpec(Strict):
    level: Literal["exact", "accurate", "classical"] = "accurate"
    of: str = "plant"
    #: how the level's size is read: orthoglide.params.DISTRIBUTIONS
    distribution: Literal["normal", "uniform", "sign", "shared", "norm"] = "norm"
    seed: Seed | None = None


def _declared(cs: dict, base: Path) -> dict | None:
    """A component's declared variables (None if its ``fmu`` is not one the core can read:
    the core reports it)."""
    fmu = cs.get("fmu")
    if not isinstance(fmu, str):
        return None
    try:
        return component_variables(fmu, base)[2]
    except ValueError:
        return None


def _true_values(cs: dict, variables: dict, fields) -> dict | None:
    """The model parameters of a component as the scenario sets them (None if one is not
    a finite number within its declared range: the core reports it)."""
    params = cs.get("parameters") or {}
    if not isinstance(params, dict):
        return None
    out = {}
    for f in fields:
        value = params.get(f, variables[f].start)
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            return None
        try:
            out[f] = float(value)
        except ValueError:
            return None
        var = variables[f]
        if not math.isfinite(out[f]) or (var.min is not None and out[f] < var.min) \
                or (var.max is not None and out[f] > var.max):
            return None
    return out


def apply(raw: dict, path: Path) -> tuple[dict, list[str]]:
    """The scenario with every ``identification`` replaced by the parameters it gives;
    and the problems found in those keys."""
    from orthoglide.params import FIELDS, IDENTIFICATION_LEVELS, Params, perturbed

    comps = raw.get("components")
    if not isinstance(comps, dict) or not any(
            isinstance(cs, dict) and "identification" in cs for cs in comps.values()):
        return raw, []
    where, base = str(path), Path(path).parent
    problems: list[str] = []
    seed = raw.get("seed", 0)
    out = {name: dict(cs) if isinstance(cs, dict) else cs for name, cs in comps.items()}
    for name, cs in out.items():
        if not isinstance(cs, dict) or "identification" not in cs:
            continue
        given = cs.pop("identification")
        if given is None:
            continue
        at = ("components", name, "identification")
        key = f"{where}: components.{name}.identification"
        try:
            ident = IdentificationSpec.model_validate(given)
        except ValidationError as exc:
            problems += validation_problems(exc, where, at, IdentificationSpec)
            continue
        mine = _declared(cs, base)
        if mine is None:
            continue                         # the component's fmu is reported by the core
        if any(f not in mine for f in FIELDS):
            problems.append(f"{key}: {cs['fmu']} has no model parameters to perturb")
            continue
        src = comps.get(ident.of)
        if not isinstance(src, dict):
            if ident.of not in comps:
                problems.append(f"{key}.of: no component {ident.of!r}{close(ident.of, comps)}")
            continue
        theirs = _declared(src, base)
        if theirs is None:
            continue
        if any(f not in theirs for f in FIELDS):
            problems.append(f"{key}.of: {ident.of!r} has no model parameters")
            continue
        true = _true_values(src, theirs, FIELDS)
        if true is None or isinstance(seed, bool) or not isinstance(seed, int) \
                or not 0 <= seed <= 2 ** 31 - 1:
            continue                   # a parameter's or the seed's own problem is reported
        geo, dyn = IDENTIFICATION_LEVELS[ident.level]
        rng_seed = ident.seed if ident.seed is not None else component_seed(seed, name, 1)
        est = perturbed(Params(**true), geo, dyn, np.random.default_rng(rng_seed),
                        ident.distribution)
        params = cs.get("parameters")
        cs["parameters"] = {**(params if isinstance(params, dict) else {}),
                            **{f: getattr(est, f) for f in FIELDS}}
    return {**raw, "components": out}, problems
