"""The stepping loop: an integer tick clock, a schedule precomputed from the rates and the
algorithm, one loop, and observers (the recorder, the profiler, progress, signals).

Time: the communication point of tick n is ``t_n = start + n * step``, computed from the
integer n as the correctly rounded value of the exact instant
(:func:`master.cosim.scenario.clock`: 3 ticks of 0.1 s are at 0.3, where 3 * 0.1 would be
0.30000000000000004; with a start of 0 and a whole rate it is ``n / rate_hz``), and every
step size is ``h = t_(n+1) - t_n`` of those values, so that ``t + h`` is exactly the next
communication point. libcosim, whose clock is integer nanoseconds, passes the same doubles
whenever the step is a whole number of nanoseconds.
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

1. every instance: ``fmi2SetupExperiment`` (the start and the stop time), then its parameters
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

An FMU may end the run itself (FMI 2.0: fmi2DoStep returns fmi2Discard and
fmi2GetBooleanStatus(fmi2Terminated) is true; FMI 3.0: fmi3DoStep sets
terminateSimulation): that is the run's normal end, not a failure. Its outputs of that step
are read, the other components finish the tick, and the run stops after it, completed,
with :attr:`RunResult.ended` naming the FMU. The tick's row is kept when the FMU completed
the step (its last successful time, fmi2GetRealStatus(fmi2LastSuccessfulTime) or fmi3DoStep's
lastSuccessfulTime, is the step's end: the standard's reading, and the row fmpy keeps);
otherwise its outputs are not those of the step's end, and the rows end at the tick before.
A true fmi2Discard (fmi2Terminated false) is a failure: this master does not retry a step
with a smaller one.
"""
from __future__ import annotations

import math
import operator
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import compiled
from .errors import Ended, Interrupted, RunError
from .messages import listed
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
    #: the tick loop that ran: "compiled", or "python: <why not compiled>"
    loop: str = ""
    #: the recorded String columns: then ``data`` is an array of objects (str in these
    #: columns, numbers in the others), else of floats
    strings: tuple[str, ...] = ()
    #: the component that ended the run by asking to (master.cosim.errors.Ended), if one
    #: did: the run is completed (reason None), its rows end where ``ended.sentence`` says
    ended: Ended | None = None

    @property
    def time(self) -> np.ndarray:
        return self.data[:, 0].astype(float, copy=False)

    def column(self, name: str) -> np.ndarray:
        """One recorded column by name (``component.variable``); KeyError if not recorded.
        A number column is floats whatever ``data`` holds; a String column, objects (str,
        and NaN in a row not reached)."""
        try:
            col = self.data[:, 1 + self.columns.index(name)]
        except ValueError:
            raise KeyError(f"{name!r} is not recorded; the columns are "
                           f"{', '.join(self.columns)}") from None
        return col if name in self.strings else col.astype(float, copy=False)


class _Slot:
    """One component in the loop: its instance, its inputs' sources and its output range."""

    def __init__(self, comp, inst, src_index, out_offset, n_out, transforms=()):
        self.comp = comp
        self.inst = inst
        self.name = comp.name
        self.every = comp.every
        self.out_offset = out_offset
        self.n_out = n_out
        self.cost = 0.0
        self.src = list(src_index)
        self.transforms = tuple(transforms)
        self.binding: tuple[list, list] = ([], [])   # (inputs, outputs): (name, type) pairs
        self.own_start: list = []     # (input position, its start): see run()
        # a callable giving the inputs from the cache (None without inputs): src_index are
        # the positions of each input's source, transforms the connections' (position,
        # function) pairs
        self.inputs = _getter(src_index)
        if transforms and self.inputs is not None:
            plain = self.inputs

            def transformed(seq):
                values = list(plain(seq))
                for k, fn in transforms:
                    values[k] = fn(values[k])
                return values

            self.inputs = transformed


def _start_value(var, default: bool = False):
    """A variable's start value as the loop exchanges it: a str for a String, else a
    number (fmpy gives a foreign FMU's start values as text); None where it has none, or
    with ``default`` '' or 0.0."""
    s = var.start
    if s is None:
        return ("" if var.type == "String" else 0.0) if default else None
    if var.type == "String":            # exchanged as str, never as a number
        return str(s)
    try:
        return float(s)
    except (TypeError, ValueError):
        return 1.0 if str(s).lower() == "true" else 0.0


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
    """An output read from a component is NaN or infinite: the run stops there, naming
    that component (the first whose output is not finite: the others' came from it) and
    the output. ``tick``: the tick whose step gave it (0: initialisation)."""

    def __init__(self, slot: _Slot, variable: str, value: float, tick: int, time):
        harm = "a non-finite value would poison every component it reaches"
        if tick == 0:
            super().__init__(slot.name, f"its output {variable} is {value} in "
                             f"initialisation ({harm})", time(0), during="initialisation")
        else:
            super().__init__(slot.name, f"its output {variable} is {value} at t = "
                             f"{time(tick):.6g} s ({harm})", time(tick - slot.every))
        self.tick = tick


def _not_finite(slot: _Slot, values) -> tuple[str, float] | None:
    """(name, value) of the first NaN or infinite number among a slot's outputs
    ``values``, or None."""
    for (name, _), value in zip(slot.binding[1], values):
        if not isinstance(value, str) and not math.isfinite(value):
            return name, value
    return None


def _check_outputs(slot: _Slot, values, tick: int, time) -> None:
    """Raise _NotFinite for the first NaN or infinite number among the outputs ``values``
    just read from ``slot`` in ``tick`` (``time``: the scenario's, of a tick). The loops
    call it where a sum of the values is not finite (a NaN or an infinity among them, or
    finite ones too large to add)."""
    found = _not_finite(slot, values)
    if found is not None:
        raise _NotFinite(slot, *found, tick, time)


def _same(a, b) -> bool:
    return a == b or (a != a and b != b)          # NaN settles too


def _initialise(sc: Scenario, slots: list, cache: list, names: list) -> None:
    """Steps 1-3 of the module docstring; ``cache`` holds the outputs afterwards.

    An output not finite once every instance has left initialisation mode stops the run,
    naming the component whose output was the first not finite in the rounds of exchange
    (in a round every input comes from the round before, so the first such round shows
    who made it), else the first in the order with one; so does another component's
    failure after that first one (a NaN input it refused). An FMU may also give such a
    value in initialisation mode and then refuse its own exit with the reason."""
    first: list = []          # the first (slot, output, value) not finite in the rounds
    try:
        _exchange(sc, slots, cache, names, first)
    except RunError as exc:
        if first and exc.component != first[0][0].name:
            raise _NotFinite(*first[0], 0, sc.time) from None
        raise
    bad = [(s, *found) for s in slots
           for found in [_not_finite(s, cache[s.out_offset:s.out_offset + s.n_out])] if found]
    if bad:
        raise _NotFinite(*(first[0] if first else bad[0]), 0, sc.time)


def _exchange(sc: Scenario, slots: list, cache: list, names: list, first: list) -> None:
    """_initialise's calls, noting in ``first`` the first output not finite."""
    for s in slots:
        s.inst.setup(sc.start_time, sc.stop_time)
        s.inst.set_parameters(s.comp.parameters)
    for s in slots:
        s.inst.enter_initialization()
        s.inst.check_parameters(s.comp.parameters)
    # inputs kept at their own start in the first round (their source had none) get their
    # source's value in the second: the exchange goes on to it even if nothing moved
    own = any(s.own_start for s in slots)
    rounds = len(slots) + 1 + own
    changed: set[int] = set()
    last: set[int] = set()
    for r in range(rounds):
        before = list(cache)
        for s in slots:
            if s.inputs is not None:
                values = s.inputs(before)
                if r == 0 and s.own_start:
                    values = list(values)
                    for k, value in s.own_start:
                        values[k] = value
                s.inst.set_inputs(values)
        for s in slots:
            if s.n_out:
                values = s.inst.get_initial_outputs()
                cache[s.out_offset:s.out_offset + s.n_out] = values
                found = None if first else _not_finite(s, values)
                if found:
                    first.append((s, *found))
        now = {i for i, (x, y) in enumerate(zip(cache, before)) if not _same(x, y)}
        if not now and (r or not own):
            break
        changed, last = now, changed
    else:
        # a loop's outputs need not all change in the same round: name those of the last two
        moving = [f"{c}.{v}" for i, (c, v) in enumerate(names) if i in changed | last]
        raise RunError("the system", f"the outputs did not settle in {rounds} rounds of "
                       f"exchange in initialisation mode: {listed(moving, 6)} still "
                       "change, so the connections make an algebraic loop through them; "
                       "break the loop (a component with a delay, or one fewer connection)",
                       0.0,
                       during="initialisation")
    for s in slots:
        s.inst.exit_initialization()
        s.inst.check_parameters(s.comp.parameters)
        if s.n_out:
            cache[s.out_offset:s.out_offset + s.n_out] = s.inst.get_outputs()


class Step(NamedTuple):
    """One component's step, prepared before the loop (the fields are unpacked in this
    order in the loop, where attribute look-ups would cost)."""

    slot: int                       # its position in the order (keys a latched input)
    every: int                      # base ticks its step spans
    inputs: Callable | None         # its input values from the cache (None: no inputs)
    set_inputs: Callable
    do_step: Callable
    get_outputs: Callable | None    # None: no output used
    lo: int                         # its outputs' range in the cache
    hi: int


#: the operations of a step table: latch a component's inputs (from the outputs of now),
#: step it with its inputs from the outputs of now, or from its latch
LATCH, STEP, STEP_LATCHED = 0, 1, 2


class Op(NamedTuple):
    code: int                       # LATCH, STEP or STEP_LATCHED
    step: Step


class GaussSeidel:
    """At each tick the components whose step ends there step in the order listed, each
    with its inputs from the outputs of now (a component listed after its source sees
    what the source reached in this tick)."""

    name = "gauss-seidel"

    def phase(self, steps: list[Step], p: int) -> list[Op]:
        return [Op(STEP, st) for st in steps if (p + 1) % st.every == 0]


class Jacobi:
    """Every component steps with its inputs from the outputs of the previous tick (the
    semantics of libcosim and ecos): those that start a step latch their inputs before
    anyone steps in the tick, and a slower component keeps them over its long step."""

    name = "jacobi"

    def phase(self, steps: list[Step], p: int) -> list[Op]:
        latch = [Op(LATCH, st) for st in steps if st.inputs is not None and p % st.every == 0]
        return latch + [Op(STEP_LATCHED if st.inputs is not None else STEP, st)
                        for st in steps if (p + 1) % st.every == 0]


#: the stepping algorithms by the name a scenario gives (an algorithm is an object whose
#: ``phase(steps, p)`` emits the operations of phase p; both loops execute them)
ALGORITHMS = {a.name: a for a in (GaussSeidel(), Jacobi())}


@dataclass(frozen=True)
class Schedule:
    """Who does what in each tick, from the rates and the algorithm, before the loop: the
    step table both executors run (the Python loop here, the compiled loop of
    :mod:`master.cosim.compiled`), which knows no algorithm.

    Tick n is phase ``n % period`` (period: the least common multiple of the components'
    ``every``, or the run's length if that is shorter). In each phase: the series inputs
    refreshed (those whose component starts a step), then the algorithm's operations."""

    period: int
    series: tuple[tuple[tuple[int, tuple], ...], ...]
    ops: tuple[tuple[Op, ...], ...]


def schedule(sc: Scenario, steps: list[Step], series: list[tuple[int, tuple, int]],
             algorithm=None) -> Schedule:
    """The :class:`Schedule` of these steps (in the order listed) and series inputs
    (cache index, values, every) under ``algorithm`` (default: the scenario's)."""
    algorithm = algorithm or ALGORITHMS[sc.algorithm]
    period = 1
    for every in [st.every for st in steps] + [e for _, _, e in series]:
        period = period * every // math.gcd(period, every)
    period = max(1, min(period, sc.n_ticks))
    shared: dict = {}                    # one tuple object per distinct phase content

    def phase(items):
        items = tuple(items)
        return shared.setdefault(items, items)

    return Schedule(
        period,
        tuple(phase((i, v) for i, v, e in series if p % e == 0) for p in range(period)),
        tuple(phase(algorithm.phase(steps, p)) for p in range(period)))


class _Timed:
    """A profiled instance: the time from setting its inputs to reading its outputs,
    added to its slot's cost (the profiler, as an observer of the calls)."""

    def __init__(self, slot: _Slot):
        self.slot, self.inst, self.c0 = slot, slot.inst, 0.0
        self.first = slot.inputs is None          # do_step starts the clock
        self.last = slot.n_out == 0               # do_step stops it

    def set_inputs(self, values) -> None:
        self.c0 = time.perf_counter()
        self.inst.set_inputs(values)

    def do_step(self, t: float, h: float) -> None:
        if self.first:
            self.c0 = time.perf_counter()
        self.inst.do_step(t, h)
        if self.last:
            self.slot.cost += time.perf_counter() - self.c0

    def get_outputs(self):
        out = self.inst.get_outputs()
        self.slot.cost += time.perf_counter() - self.c0
        return out


class _Recorder:
    """The observer that keeps a row per tick in ``data`` (row k: tick k, the time then
    the recorded values) and hands them on in batches (``sink(first_tick, rows)``) every
    FLUSH_ROWS ticks. The compiled loop writes its rows into ``data`` itself and sets
    ``count``."""

    def __init__(self, cache: list, rec_idx: list[int], sink, data: np.ndarray):
        self.cache, self.sink = cache, sink
        self.record = _getter(rec_idx) or (lambda seq: ())
        self.data = data
        self.count = 0                   # ticks recorded: rows 1 .. count
        self.flushed = 0                 # ticks handed to the sink

    def __call__(self, done: int, t_now: float) -> None:
        self.keep(done, t_now)
        if done - self.flushed >= FLUSH_ROWS:
            self.check()

    def keep(self, done: int, t_now: float) -> None:
        """Row ``done`` from the outputs now."""
        row = self.data[done]
        row[0] = t_now
        row[1:] = self.record(self.cache)
        self.count = done

    def check(self) -> None:
        """Hand on the rows not handed on yet (their outputs were checked as they were
        read)."""
        lo, hi = self.flushed, self.count
        if hi > lo and self.sink is not None:
            self.sink(lo + 1, self.data[lo + 1:hi + 1, 1:].tolist())
        self.flushed = hi


def _stopper(flag: list):
    """The observer that ends the run at a tick boundary once a signal set ``flag[0]``."""
    def observe(done: int, t_now: float) -> None:
        if flag[0]:
            raise Interrupted(flag[0], t_now)
    return observe


def _run_compiled(sc: Scenario, fast, cache: list, recorder, observers,
                  counter: list) -> None:
    """The ticks in the compiled loop (``fast``, its :class:`master.cosim.compiled.Plan`),
    in chunks that end where the recorder flushes, each writing its rows into the
    recorder's data; the observers after each chunk; ``counter[0]``: the ticks done."""
    n = 0
    try:
        while n < sc.n_ticks:
            end = min(n + FLUSH_ROWS - n % FLUSH_ROWS, sc.n_ticks)
            done, failure = fast.run(n, end, recorder.data[1 + n:1 + end])
            n += done
            counter[0] = n
            recorder.count = n
            if failure is not None:
                slot, what, status = failure
                if what == "ended":          # tick n done, the slot asked to end in it
                    raise _ended(slot, status, n, sc.time)
                if what is None:             # an output not finite, read in tick n + 1
                    _check_outputs(slot, fast.cache[slot.out_offset:slot.out_offset +
                                                     slot.n_out].tolist(), n + 1, sc.time)
                elif what == "fmi2DoStep":
                    slot.inst._fail(what, status, slot.inst._t)
                else:                        # as each instance reports it in the Python loop
                    slot.inst._fail(what, status)
            if n - recorder.flushed >= FLUSH_ROWS:
                recorder.check()
            for observe in observers:
                observe(n, sc.time(n))
    finally:
        cache[:] = fast.cache.tolist()


def _ended(slot: _Slot, reached, n: int, time) -> Ended | RunError:
    """What the compiled loop's end of tick ``n`` (counted from 1) means, its ``slot``
    having asked to end in it (``reached``: an FMI 3.0 FMU's lastSuccessfulTime): the
    :class:`Ended` the instance gives in the Python loop, from the same times."""
    t_begin = slot.inst._t
    t_next = time(n)
    if reached is not None:
        return slot.inst.ended(t_begin, t_next - t_begin, reached)
    end = slot.inst.ended(t_begin, t_next - t_begin)
    return end if end is not None else RunError(
        slot.name, "fmi2GetBooleanStatus(fmi2Terminated) said true, then false", t_begin)


def _run_mode(instances: dict) -> str:
    modes = sorted({inst.mode for inst in instances.values()})
    return "+".join(modes) if modes else "?"


def run(sc: Scenario, instances: dict, setup_time_s: float = 0.0, profile: bool = False,
        progress=None, sink=None, stop: list | None = None,
        mode: str | None = None, loop: str = "auto") -> RunResult:
    """Initialise and step ``instances`` (name -> instance) through the scenario.

    ``sink(first_tick, rows)`` receives the recorded rows as the run goes (every
    FLUSH_ROWS ticks; row k is tick k, the t = 0 row first); ``progress(ticks_done)`` is
    called after every tick; ``stop`` is a one-item list a signal handler sets to the
    signal's number: the run then ends at the next tick. ``mode`` names the run in its
    result (default: the instances' own). ``loop``: ``compiled`` runs the ticks compiled
    where :mod:`master.cosim.compiled` can (same results; progress, the sink and signals
    are then served every FLUSH_ROWS ticks), ``auto`` too unless the run is too short to
    repay loading it, ``python`` always in Python."""
    used = _used_outputs(sc)
    # the output cache: every used output of every component, one flat list
    offsets, names, start = {}, [], []
    unknown: set[int] = set()           # outputs without a start value
    for c in sc.components:
        offsets[c.name] = len(names)
        for v in used[c.name]:
            names.append((c.name, v))
            value = _start_value(c.variables[v])
            if value is None:           # calculated: known once the FMU is initialising
                unknown.add(len(start))
                value = _start_value(c.variables[v], default=True)
            start.append(value)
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
            start.append(given.values[0] if given.initial is None else given.initial)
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
        slots[-1].binding = (inputs, outputs)
        # an input fed by an output that has no start value keeps its own start in the
        # first round of initialisation: the master never sets a value it made up (a 0
        # that is no item of an Enumeration, say)
        slots[-1].own_start = [(k, own) for k, (v, src, _) in enumerate(feeds[c.name])
                               if src in unknown
                               and (own := _start_value(c.variables[v])) is not None]

    rec_idx = [index[r] for r in sc.record]
    columns = [f"{a}.{b}" for a, b in sc.record]
    # a String column cannot live in an array of floats: with one, the rows are objects
    # (the all-numbers case keeps its float array, which the compiled loop writes into)
    strings = tuple(f"{a}.{b}" for a, b in sc.record
                    if sc.component(a).variables[b].type == "String")
    data = np.full((sc.n_ticks + 1, len(rec_idx) + 1), np.nan,
                   dtype=object if strings else float)
    started = False                     # row 0 holds the outputs of initialisation
    cache = list(start)
    recorder = _Recorder(cache, rec_idx, sink, data)
    observers = [recorder]
    if progress is not None:
        observers.append(lambda done, t_now: progress(done))
    observers.append(_stopper(stop if stop is not None else [0]))
    n_done = 0
    reason = None
    interrupted = None
    ended = None
    slow: str | None = "the run ended before its ticks"
    t0 = t_start = time.perf_counter()
    try:
        _initialise(sc, slots, cache, names)
        data[0, 0] = sc.time(0)
        data[0, 1:] = [cache[i] for i in rec_idx]
        started = True
        setup_time_s += time.perf_counter() - t0
        if sink is not None:
            sink(0, [tuple(data[0, 1:])])

        # -- the tick loop -----------------------------------------------------------------
        # everything the loop touches is prepared here: bound methods, index getters and
        # the schedule
        calls = [_Timed(s) if profile else s.inst for s in slots]
        plan = schedule(sc, [Step(k, s.every, s.inputs, calls[k].set_inputs, calls[k].do_step,
                                  calls[k].get_outputs if s.n_out else None, s.out_offset,
                                  s.out_offset + s.n_out) for k, s in enumerate(slots)],
                        series)
        clock = time.perf_counter
        slow = compiled.why_not(slots, series, profile, sc.n_ticks, loop)
        if slow is None:
            t0 = clock()
            fast = compiled.Plan(slots, plan, rec_idx, cache, sc.clock, profile)
            setup_time_s += clock() - t0
            t_start = clock()
            counter = [0]
            try:
                _run_compiled(sc, fast, cache, recorder, observers[1:], counter)
            finally:
                n_done = counter[0]
                if profile:
                    for s, secs in zip(slots, fast.seconds()):
                        s.cost = secs
        else:
            period, series_at, ops_at = plan.period, plan.series, plan.ops
            latched: dict[int, tuple] = {}
            a, b, c, s0 = sc.clock                 # tick n at (a + b * n) / c + s0
            t_start = clock()
            for n in range(sc.n_ticks):
                p = n % period
                for i, values in series_at[p]:
                    cache[i] = values[n]
                t_next = (a + b * (n + 1)) / c + s0
                for code, (slot, every, inputs, set_inputs, do_step, get_outputs, lo,
                           hi) in ops_at[p]:
                    if code == LATCH:
                        latched[slot] = inputs(cache)
                        continue
                    if inputs is not None:
                        set_inputs(latched.pop(slot) if code == STEP_LATCHED else inputs(cache))
                    t_begin = (a + b * (n + 1 - every)) / c + s0
                    try:
                        do_step(t_begin, t_next - t_begin)
                    except Ended as exc:     # the others still finish the tick
                        ended = ended or exc
                    if get_outputs is not None:
                        cache[lo:hi] = out = get_outputs()
                        try:
                            suspect = sum(out) * 0.0       # NaN if one is not finite
                        except TypeError:                  # a String among them
                            suspect = True
                        if suspect:
                            _check_outputs(slots[slot], out, n + 1, sc.time)
                if ended is not None:
                    recorder.keep(n + 1, t_next)       # the tick done: its row
                    n_done = n + 1
                    raise ended
                n_done = n + 1
                for observe in observers:
                    observe(n_done, t_next)
        wall = clock() - t_start
        recorder.check()
        for s in slots:        # a tunable parameter an FMU reset during the run is caught here
            s.inst.check_parameters(s.comp.parameters, "the last step")
    except Ended as exc:
        # an FMU asked to end the run in the tick n_done counts (the other components
        # finished it): its row is kept if that FMU completed its step, as fmpy keeps it,
        # else the rows end at the tick before (its outputs are not those of t_(n_done))
        wall = time.perf_counter() - t_start
        if not exc.complete:
            n_done -= 1
            recorder.count = n_done
        ended = exc
        try:
            recorder.check()
            for s in slots:
                s.inst.check_parameters(s.comp.parameters, "the last step")
        except RunError as err:
            reason, ended = str(err), None
    except RunError as exc:
        reason, ended = str(exc), None       # a failure in the tick an FMU ended wins
        interrupted = getattr(exc, "signum", None)
        if isinstance(exc, _NotFinite):
            recorder.keep(exc.tick, sc.time(exc.tick))   # the row of the bad value is kept
            n_done = exc.tick
            started = True
        wall = time.perf_counter() - t_start
    finally:
        for s in slots:
            s.inst.terminate()

    costs = {}
    if profile and n_done:
        for s in slots:
            steps_of = (n_done + s.every - 1) // s.every
            costs[s.name] = s.cost / steps_of * 1e6
    # a run that failed in initialisation has no row: not one of empty cells
    return RunResult(sc, mode or _run_mode(instances), columns,
                     data[: n_done + 1] if started else data[:0],
                     reason is None, reason, n_done, wall, setup_time_s, costs,
                     interrupted=interrupted,
                     loop="compiled" if slow is None else f"python: {slow}", strings=strings,
                     ended=ended)


def make_instances(sc: Scenario, mode: str, fmu_dir: Path | None = None,
                   unpack_root: Path | None = None, report=None,
                   stop: list | None = None) -> dict:
    """Instantiate every component: ``fmu`` (a library's kind built into its FMU if
    needed) or ``in-process`` (a library's kind, its model driven directly). ``stop``:
    the run's signal flag (as :func:`run` takes it), which an isolated FMU's waits look at
    (:mod:`master.cosim.isolation`: a signal ends the run whatever its process does)."""
    from . import kinds
    from .fmu_info import model_description
    from .instances import FmuInstance, FmuInstance3, PyInstance, StepInstance

    out = {}
    try:
        for c in sc.components:
            if mode == "in-process":
                kind = kinds.get(c.kind) if c.kind else None
                obj = kind.model() if kind is not None else None
                out[c.name] = (StepInstance(c, obj, kind.errors)
                               if hasattr(obj, "step_arrays") else PyInstance(c))
                continue
            if c.fmu_path is not None:
                path = c.fmu_path
            else:
                lib = kinds.library_of(c.kind)
                path = lib.fmu(c.kind, Path(fmu_dir) if fmu_dir else lib.default_fmu_dir,
                               c.flavour, report)
            fmi3 = model_description(path).fmiVersion == "3.0"
            if c.isolation == "process":
                from .isolation import IsolatedInstance

                out[c.name] = IsolatedInstance(c, path, fmi3, unpack_root, c.timeout_s,
                                               stop)
            else:
                out[c.name] = (FmuInstance3 if fmi3 else FmuInstance)(c, path, unpack_root)
    except BaseException:
        for inst in out.values():
            inst.terminate()
        raise
    return out
