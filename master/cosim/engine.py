"""The stepping loop: an integer tick clock, a fixed order, one recorder.

Time: the communication point of tick n is ``t_n = n / rate_hz``, computed from the integer
n (the correctly rounded value of the exact instant: 3 / 10 is 0.3, where 3 * 0.1 would be
0.30000000000000004), and every step size is ``h = t_(n+1) - t_n`` of those values, so
that ``t + h`` is exactly the next communication point. libcosim, whose clock is integer
nanoseconds, passes the same doubles whenever the step is a whole number of nanoseconds.
The ``time`` column of the results holds the same values.

A component with ``rate_hz`` steps every ``every = rate_hz_base / rate_hz`` ticks, in the
tick that reaches its next communication point: at tick n when ``every`` divides n + 1,
over [t_(n+1-every), t_(n+1)]. So its step ends where the components before it in the
order have just arrived, and a slow sampler (a 100 Hz camera) reads the pose of the
instant it stamps its frame with.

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

Initialisation, the same whatever the listed order and the algorithm:

1. every instance: ``fmi2SetupExperiment`` (start 0, the stop time), then its parameters
   (after the set-up, because some exporters reset their parameters there), then
   ``fmi2EnterInitializationMode``; each parameter is read back, and one that does not
   hold the value set is an error naming the FMU, the variable and both values;
2. outputs exchanged in initialisation mode until they stop changing: in each round,
   every instance gets its inputs from the outputs of the previous round (the start
   values at first), then every output is read. A system without an algebraic loop
   settles in at most as many rounds as it has components (a chain of n components
   needs n); outputs still changing after one more round are an algebraic loop, an
   error naming them;
3. every instance exits initialisation mode; the parameters are read back again and the
   outputs read. The first recorded row (t = 0) holds these outputs.

After the last step the parameters are read back once more: one an FMU changed during the
run (a tunable parameter it resets) marks the run as not completed, with both values.
"""
from __future__ import annotations

import operator
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import Interrupted, RunError
from .scenario import Scenario

#: rows handed to a run's sink (master.cosim.results.RunFiles.rows) at a time
FLUSH_ROWS = 256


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
    fmu_output: str = ""           # what the FMUs wrote on standard output (master.cosim.capture)
    interrupted: int | None = None  # the signal that stopped the run, if one did

    @property
    def time(self) -> np.ndarray:
        return self.data[:, 0]

    def column(self, name: str) -> np.ndarray:
        """One recorded column by name (``component.variable``); KeyError if not recorded."""
        try:
            return self.data[:, 1 + self.columns.index(name)]
        except ValueError:
            raise KeyError(f"{name!r} is not recorded; the columns are "
                           f"{', '.join(self.columns)}") from None


class _Slot:
    """One component in the loop: its instance, its inputs' sources and its output range."""

    def __init__(self, comp, inst, src_index, out_offset, n_out, transforms=()):
        self.comp = comp
        self.inst = inst
        self.name = comp.name
        self.every = comp.every
        self.src_index = src_index     # positions in the output cache of each input's source
        self.out_offset = out_offset
        self.n_out = n_out
        self.cost = 0.0
        # a callable giving the inputs from the cache (None without inputs), with the
        # connections' transformations applied (positions, functions)
        self.inputs = _getter(src_index)
        if transforms and self.inputs is not None:
            plain = self.inputs

            def transformed(seq):
                values = list(plain(seq))
                for k, fn in transforms:
                    values[k] = fn(values[k])
                return values

            self.inputs = transformed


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


class _NotFinite(RunError):
    """A recorded output is NaN or infinite: the run stops there (``row``: rows index)."""

    def __init__(self, component: str, message: str, time: float, row: int):
        super().__init__(component, message, time)
        self.row = row


def _check_finite(rows: list, start: int, columns: list[str], rate: float) -> None:
    """Raise _NotFinite at the first NaN or infinite value among rows[start:] (rows[k] is
    tick k + 1): a non-finite output passed on would make every later value meaningless,
    and the component that produced it must be the one named."""
    if start >= len(rows) or not columns:
        return
    found = _first_not_finite(rows[start:], columns)
    if found is None:
        return
    r, component, variable, value = found
    tick = start + r + 1
    raise _NotFinite(component, f"its output {variable} is {value} at t = {tick / rate:.6g} s "
                     "(a non-finite value would poison every component it reaches)",
                     (tick - 1) / rate, start + r)


def _first_not_finite(rows, columns: list[str]):
    """(row index, component, variable, value) of the first NaN or infinite value in rows
    (row by row, in the columns' order), or None."""
    block = np.asarray(rows, dtype=float).reshape(len(rows), len(columns))
    bad = ~np.isfinite(block)
    if not bad.any():
        return None
    r, c = (int(i) for i in np.argwhere(bad)[0])
    component, variable = columns[c].split(".", 1)
    return r, component, variable, block[r, c]


def _same(a, b) -> bool:
    return a == b or (a != a and b != b)          # NaN settles too


def _initialise(sc: Scenario, slots: list, cache: list, names: list) -> None:
    """Steps 1-3 of the module docstring; ``cache`` holds the outputs afterwards."""
    for s in slots:
        s.inst.setup(0.0, sc.stop_time)
        s.inst.set_parameters(s.comp.parameters)
    for s in slots:
        s.inst.enter_initialization()
        s.inst.check_parameters(s.comp.parameters)
    rounds = len(slots) + 1
    changed: set[int] = set()
    last: set[int] = set()
    for _ in range(rounds):
        before = list(cache)
        for s in slots:
            if s.inputs is not None:
                s.inst.set_inputs(s.inputs(before))
        for s in slots:
            if s.n_out:
                cache[s.out_offset:s.out_offset + s.n_out] = s.inst.get_initial_outputs()
        now = {i for i, (x, y) in enumerate(zip(cache, before)) if not _same(x, y)}
        if not now:
            break
        changed, last = now, changed
    else:
        # a loop's outputs need not all change in the same round: name those of the last two
        moving = [f"{c}.{v}" for i, (c, v) in enumerate(names) if i in changed | last]
        shown = ", ".join(moving[:6]) + (f" and {len(moving) - 6} more" if len(moving) > 6
                                         else "")
        raise RunError("the system", f"the outputs did not settle in {rounds} rounds of "
                       f"exchange in initialisation mode: {shown} still change, so the "
                       "connections make an algebraic loop through them; break the loop "
                       "(a component with a delay, or one fewer connection)", 0.0,
                       during="initialisation")
    for s in slots:
        s.inst.exit_initialization()
        s.inst.check_parameters(s.comp.parameters)
        if s.n_out:
            cache[s.out_offset:s.out_offset + s.n_out] = s.inst.get_outputs()


def run(sc: Scenario, instances: dict, setup_time_s: float = 0.0, profile: bool = False,
        progress=None, sink=None, stop: list | None = None) -> RunResult:
    """Initialise and step ``instances`` (name -> instance) through the scenario.

    ``sink(first_tick, rows)`` receives the recorded rows as the run goes (every
    FLUSH_ROWS ticks; row k is tick k, the t = 0 row first); ``stop`` is a one-item list a
    signal handler sets to the signal's number: the run then ends at the next tick."""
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
        feeds[con.dst].append((con.dst_var, index[(con.src, con.src_var)],
                               con.transform if con.transformed else None))
    # inputs given values: one more cache entry each, after the outputs. A series entry is
    # set to its sample at the start of each step of its component (every tick for most)
    series = []
    every_of = {c.name: c.every for c in sc.components}
    for given in sc.inputs:
        feeds[given.component].append((given.variable, len(start), None))
        if given.values is None:
            start.append(given.constant)
        else:
            start.append(given.values[0])
            series.append((len(start) - 1, given.values, every_of[given.component]))

    slots = []
    for c in sc.components:
        inst = instances[c.name]
        inputs = [(v, c.variables[v].type) for v, _, _ in feeds[c.name]]
        outputs = [(v, c.variables[v].type) for v in used[c.name]]
        inst.bind(inputs, outputs)
        slots.append(_Slot(c, inst, [i for _, i, _ in feeds[c.name]], offsets[c.name],
                           len(outputs), [(k, f) for k, (_, _, f) in enumerate(feeds[c.name])
                                          if f is not None]))

    rec_idx = [index[r] for r in sc.record]
    columns = [f"{a}.{b}" for a, b in sc.record]
    data = np.full((sc.n_ticks + 1, len(rec_idx) + 1), np.nan)
    cache = list(start)
    rate = sc.rate_hz
    n_done = 0
    rows: list = []
    reason = None
    interrupted = None
    t0 = t_start = time.perf_counter()
    try:
        _initialise(sc, slots, cache, names)
        data[0, 0] = 0.0
        data[0, 1:] = [cache[i] for i in rec_idx]
        found = _first_not_finite([data[0, 1:]], columns) if columns else None
        if found is not None:
            _, component, variable, value = found
            raise RunError(component, f"its output {variable} is {value} after "
                           "initialisation", 0.0, during="initialisation")
        setup_time_s += time.perf_counter() - t0
        halt = stop if stop is not None else [0]
        if sink is not None:
            sink(0, [tuple(data[0, 1:])])
        flushed = 0                      # rows (ticks 1..) checked and handed to the sink

        def end_tick(done: int, t_now: float) -> None:
            """Record the tick; stop on a signal; check and hand on rows in batches."""
            nonlocal flushed
            rows.append(record(cache))
            if progress is not None:
                progress(done)
            if halt[0]:
                raise Interrupted(halt[0], t_now)
            if done - flushed >= FLUSH_ROWS:
                _check_finite(rows, flushed, columns, rate)
                if sink is not None:
                    sink(flushed + 1, rows[flushed:done])
                flushed = done

        # -- the tick loop -----------------------------------------------------------------
        # everything the loop touches is prepared here: bound methods and index getters
        plan = [(s.every, s.inputs, s.inst.set_inputs,
                 s.inst.do_step, s.inst.get_outputs if s.n_out else None, s.out_offset,
                 s.out_offset + s.n_out, s) for s in slots]
        record = _getter(rec_idx) or (lambda seq: ())
        jacobi = sc.algorithm == "jacobi"
        clock = time.perf_counter
        t_start = clock()
        single_rate = not jacobi and not profile and all(s.every == 1 for s in slots)
        fast = [(inputs, set_inputs, do_step, get_outputs, lo, hi)
                for _, inputs, set_inputs, do_step, get_outputs, lo, hi, _ in plan]
        t = 0.0
        for n in range(sc.n_ticks if single_rate else 0):
            # the common case, with nothing to decide per component: same steps as below
            for i, values, _ in series:
                cache[i] = values[n]
            t_next = (n + 1) / rate
            h = t_next - t
            for inputs, set_inputs, do_step, get_outputs, lo, hi in fast:
                if inputs is not None:
                    set_inputs(inputs(cache))
                do_step(t, h)
                if get_outputs is not None:
                    cache[lo:hi] = get_outputs()
            t = t_next
            n_done = n + 1
            end_tick(n_done, t)
        latched: dict[int, tuple] = {}
        for n in range(0 if single_rate else sc.n_ticks):
            for i, values, every in series:
                if n % every == 0:
                    cache[i] = values[n]
            src = list(cache) if jacobi else cache
            t_next = (n + 1) / rate
            for k, (every, inputs, set_inputs, do_step, get_outputs, lo, hi, s) in \
                    enumerate(plan):
                if jacobi and inputs is not None and n % every == 0:
                    latched[k] = inputs(src)     # Jacobi: inputs as the long step starts
                if (n + 1) % every:
                    continue
                if profile:
                    c0 = clock()
                if inputs is not None:
                    set_inputs(latched.pop(k) if jacobi else inputs(src))
                t_begin = (n + 1 - every) / rate
                do_step(t_begin, t_next - t_begin)
                if get_outputs is not None:
                    cache[lo:hi] = get_outputs()
                if profile:
                    s.cost += clock() - c0
            n_done = n + 1
            end_tick(n_done, t_next)
        wall = clock() - t_start
        _check_finite(rows, flushed, columns, rate)
        for s in slots:        # a tunable parameter an FMU reset during the run is caught here
            s.inst.check_parameters(s.comp.parameters, "the last step")
    except RunError as exc:
        reason = str(exc)
        interrupted = getattr(exc, "signum", None)
        if isinstance(exc, _NotFinite):
            n_done = exc.row + 1                 # keep the rows up to the first bad one
        wall = time.perf_counter() - t_start
    finally:
        for s in slots:
            s.inst.terminate()
    if n_done:
        data[1:n_done + 1, 0] = np.arange(1, n_done + 1) / rate
        data[1:n_done + 1, 1:] = np.array(rows[:n_done], dtype=float).reshape(n_done, -1)

    costs = {}
    if profile and n_done:
        for s in slots:
            steps_of = (n_done + s.every - 1) // s.every
            costs[s.name] = s.cost / steps_of * 1e6
    return RunResult(sc, next(iter(instances.values())).mode if instances else "?", columns,
                     data[: n_done + 1], reason is None, reason, n_done, wall, setup_time_s,
                     costs, interrupted=interrupted)


def make_instances(sc: Scenario, mode: str, fmu_dir: Path | None = None,
                   unpack_root: Path | None = None) -> dict:
    """Instantiate every component: ``fmu`` (a library's kind built into its FMU if
    needed) or ``in-process`` (a library's kind, its model driven directly)."""
    from . import kinds
    from .fmu_info import model_description
    from .instances import FmuInstance, FmuInstance3, PyInstance

    out = {}
    try:
        for c in sc.components:
            if mode == "in-process":
                out[c.name] = PyInstance(c)
                continue
            if c.fmu_path is not None:
                path = c.fmu_path
            else:
                lib = kinds.library_of(c.kind)
                path = lib.fmu(c.kind, Path(fmu_dir) if fmu_dir else lib.default_fmu_dir)
            fmi3 = model_description(path).fmiVersion == "3.0"
            if c.isolation == "process":
                from .isolation import IsolatedInstance

                out[c.name] = IsolatedInstance(c, path, fmi3, unpack_root, c.timeout_s)
            else:
                out[c.name] = (FmuInstance3 if fmi3 else FmuInstance)(c, path, unpack_root)
    except BaseException:
        for inst in out.values():
            inst.terminate()
        raise
    return out
