"""The stepping loop: an integer tick clock, a fixed order, one recorder.

Time is ``t_n = n * step`` from the integer tick n (never an accumulated sum). A
component with ``rate_hz`` steps every ``every = rate_hz_base / rate_hz`` ticks, with a
step of ``every * step``, in the tick that reaches its next communication point: at tick n
when ``every`` divides n + 1, over [t_(n+1-every), t_(n+1)]. So its step ends where the
components before it in the order have just arrived, and a slow sampler (a 100 Hz camera)
reads the pose of the instant it stamps its frame with.

Order and data exchange (``gauss-seidel``, the default): at each tick the components
step in the order the scenario lists them; just before its step, a component's inputs
are set from the current outputs of its sources, and just after, its outputs are read.
So a component listed after its source sees the value the source reached in this tick;
listed before, the value of the previous tick. The paper's loop is listed plant,
sensors, trajectory, controller: the plant integrates [t_n, t_n+1] under the force held
from the controller's last sample, the sensors sample the pose it reached, and the
controller computes the force for the next interval from data at t_n+1, with no
computation delay. ``jacobi`` sets every component's inputs from the outputs of the
previous tick (the semantics of libcosim and ecos); a component slower than the base tick
gets them as its long step starts, as libcosim does.

Initialisation: parameters are set, every instance enters initialisation mode, then in
the listed order each one gets its inputs from the outputs known so far (the start
values of outputs not yet initialised) and exits initialisation mode; its outputs are
read at once. The first recorded row (t = 0) is taken after that.
"""
from __future__ import annotations

import operator
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import RunError
from .scenario import Scenario


@dataclass
class RunResult:
    scenario: Scenario
    mode: str
    columns: list[str]
    data: np.ndarray               # rows recorded so far: time, then the columns
    completed: bool
    reason: str | None
    steps: int                     # base ticks done
    wall_time_s: float             # stepping loop only
    setup_time_s: float            # build, load, instantiate, initialise
    step_cost_us: dict[str, float] = field(default_factory=dict)


class _Slot:
    """One component in the loop: its instance, its inputs' sources and its output range."""

    def __init__(self, comp, inst, src_index, out_offset, n_out):
        self.comp = comp
        self.inst = inst
        self.name = comp.name
        self.every = comp.every
        self.src_index = src_index     # positions in the output cache of each input's source
        self.out_offset = out_offset
        self.n_out = n_out
        self.cost = 0.0


def _used_outputs(sc: Scenario) -> dict[str, list[str]]:
    used: dict[str, list[str]] = {c.name: [] for c in sc.components}
    for c in sc.connections:
        if c.src_var not in used[c.src]:
            used[c.src].append(c.src_var)
    for cname, vname in (*sc.record, *sc.reference, *sc.actual):
        if vname not in used[cname]:
            used[cname].append(vname)
    return used


def _getter(indices):
    """A fast callable returning a tuple of the items at ``indices`` (None if empty)."""
    if not indices:
        return None
    if len(indices) == 1:
        i = indices[0]
        return lambda seq: (seq[i],)
    return operator.itemgetter(*indices)


def run(sc: Scenario, instances: dict, setup_time_s: float = 0.0, profile: bool = False,
        progress=None) -> RunResult:
    """Initialise and step ``instances`` (name -> instance) through the scenario."""
    used = _used_outputs(sc)
    # the output cache: every used output of every component, one flat list
    offsets, names, start = {}, [], []
    for c in sc.components:
        offsets[c.name] = len(names)
        for v in used[c.name]:
            names.append((c.name, v))
            s = c.variables[v].start
            try:                        # fmpy gives a foreign FMU's start values as strings
                start.append(float(s) if s is not None else 0.0)
            except (TypeError, ValueError):
                start.append(1.0 if str(s).lower() == "true" else 0.0)
    index = {n: i for i, n in enumerate(names)}
    feeds: dict[str, list] = {c.name: [] for c in sc.components}
    for con in sc.connections:
        feeds[con.dst].append((con.dst_var, index[(con.src, con.src_var)]))

    slots = []
    for c in sc.components:
        inst = instances[c.name]
        inputs = [(v, c.variables[v].type) for v, _ in feeds[c.name]]
        outputs = [(v, c.variables[v].type) for v in used[c.name]]
        inst.bind(inputs, outputs)
        slots.append(_Slot(c, inst, [i for _, i in feeds[c.name]], offsets[c.name],
                           len(outputs)))

    rec_idx = [index[r] for r in sc.record]
    columns = [f"{a}.{b}" for a, b in sc.record]
    data = np.full((sc.n_ticks + 1, len(rec_idx) + 1), np.nan)
    cache = list(start)
    step = sc.step
    n_done = 0
    rows: list = []
    reason = None
    t0 = t_start = time.perf_counter()
    try:
        # -- initialisation ----------------------------------------------------------------
        for s in slots:
            s.inst.set_parameters(s.comp.parameters)
        for s in slots:
            s.inst.enter_initialization(0.0, sc.stop_time)
        for s in slots:
            if s.src_index:
                s.inst.set_inputs([cache[i] for i in s.src_index])
            s.inst.exit_initialization()
            if s.n_out:
                cache[s.out_offset:s.out_offset + s.n_out] = s.inst.get_outputs()
        data[0, 0] = 0.0
        data[0, 1:] = [cache[i] for i in rec_idx]
        setup_time_s += time.perf_counter() - t0

        # -- the tick loop -----------------------------------------------------------------
        # everything the loop touches is prepared here: bound methods and index getters
        plan = [(s.every, s.every * step, _getter(s.src_index), s.inst.set_inputs,
                 s.inst.do_step, s.inst.get_outputs if s.n_out else None, s.out_offset,
                 s.out_offset + s.n_out, s) for s in slots]
        record = _getter(rec_idx) or (lambda seq: ())
        jacobi = sc.algorithm == "jacobi"
        clock = time.perf_counter
        t_start = clock()
        single_rate = not jacobi and not profile and all(s.every == 1 for s in slots)
        fast = [(inputs, set_inputs, do_step, get_outputs, lo, hi)
                for _, _, inputs, set_inputs, do_step, get_outputs, lo, hi, _ in plan]
        for n in range(sc.n_ticks if single_rate else 0):
            # the common case, with nothing to decide per component: same steps as below
            t = n * step
            for inputs, set_inputs, do_step, get_outputs, lo, hi in fast:
                if inputs is not None:
                    set_inputs(inputs(cache))
                do_step(t, step)
                if get_outputs is not None:
                    cache[lo:hi] = get_outputs()
            n_done = n + 1
            rows.append(record(cache))
            if progress is not None:
                progress(n_done)
        latched: dict[int, tuple] = {}
        for n in range(0 if single_rate else sc.n_ticks):
            src = list(cache) if jacobi else cache
            for k, (every, h, inputs, set_inputs, do_step, get_outputs, lo, hi, s) in \
                    enumerate(plan):
                if jacobi and inputs is not None and n % every == 0:
                    latched[k] = inputs(src)     # Jacobi: inputs as the long step starts
                if (n + 1) % every:
                    continue
                if profile:
                    c0 = clock()
                if inputs is not None:
                    set_inputs(latched.pop(k) if jacobi else inputs(src))
                do_step((n + 1 - every) * step, h)
                if get_outputs is not None:
                    cache[lo:hi] = get_outputs()
                if profile:
                    s.cost += clock() - c0
            n_done = n + 1
            rows.append(record(cache))
            if progress is not None:
                progress(n_done)
        wall = clock() - t_start
    except RunError as exc:
        reason = str(exc)
        wall = time.perf_counter() - t_start
    finally:
        for s in slots:
            s.inst.terminate()
    if n_done:
        data[1:n_done + 1, 0] = np.arange(1, n_done + 1) * step
        data[1:n_done + 1, 1:] = np.array(rows[:n_done], dtype=float).reshape(n_done, -1)

    costs = {}
    if profile and n_done:
        for s in slots:
            steps_of = (n_done + s.every - 1) // s.every
            costs[s.name] = s.cost / steps_of * 1e6
    return RunResult(sc, next(iter(instances.values())).mode if instances else "?", columns,
                     data[: n_done + 1], reason is None, reason, n_done, wall, setup_time_s,
                     costs)


def make_instances(sc: Scenario, mode: str, fmu_dir: Path | None = None,
                   unpack_root: Path | None = None) -> dict:
    """Instantiate every component: ``fmu`` (building our FMUs if needed) or ``in-process``."""
    from . import build
    from .fmu_info import model_description
    from .instances import FmuInstance, FmuInstance3, PyInstance

    out = {}
    try:
        for c in sc.components:
            if mode == "in-process":
                out[c.name] = PyInstance(c)
            else:
                path = c.fmu_path or build.build(c.kind, fmu_dir or build.DEFAULT_OUT)[0]
                fmi3 = model_description(path).fmiVersion == "3.0"
                out[c.name] = (FmuInstance3 if fmi3 else FmuInstance)(c, path, unpack_root)
    except BaseException:
        for inst in out.values():
            inst.terminate()
        raise
    return out
