"""The master's exceptions: what the CLI turns into a one-line message and an exit code."""
from __future__ import annotations


def quoted(value, limit: int = 80) -> str:
    """A value as a message quotes it: its repr in full if short, else its start and its
    length (a hostile argument or address does not fill the line)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 20]}... ({len(text)} characters)"


class MasterError(Exception):
    """Base of every error the CLI reports without a traceback."""

    exit_code = 1


class InputError(MasterError):
    """Something the user gave is wrong (a file, a key, an argument); nothing was run.

    ``problems`` holds one sentence per problem, each naming the file and the key.
    """

    exit_code = 2

    def __init__(self, problems: list[str] | str):
        self.problems = [problems] if isinstance(problems, str) else list(dict.fromkeys(problems))
        super().__init__("\n".join(self.problems))


class ScenarioError(InputError):
    """A scenario, sweep or SSP file (or a file it names) is wrong; nothing was loaded."""


class ResultsError(InputError):
    """A results folder or file given to a command cannot be read as one of ours."""


class RunError(MasterError):
    """A component failed during a run (an FMI call returned an error)."""

    exit_code = 1

    def __init__(self, component: str, message: str, time: float, during: str = "step"):
        self.component = component
        self.message = message
        self.time = time
        where = {"step": f"in its step from t = {time:.6g} s", "initialisation":
                 "during initialisation", "loading": "to load"}[during]
        super().__init__(f"{component} failed {where}: {message}")


class Interrupted(RunError):
    """The run was stopped by a signal (SIGINT, SIGTERM) at a tick boundary."""

    def __init__(self, signum: int, time: float):
        import signal

        self.signum = signum
        self.exit_code = 128 + signum
        name = signal.Signals(signum).name
        super().__init__("the run", f"interrupted by {name} at t = {time:.6g} s; the rows "
                         "up to there are written", time)


class Ended(Exception):
    """A component asked to end the simulation in its step from ``start`` to ``end``
    (FMI 2.0: fmi2DoStep returned fmi2Discard with fmi2Terminated true; FMI 3.0:
    fmi3DoStep set terminateSimulation): the normal end of a run, not a failure, so not a
    :class:`MasterError`. ``reached``: the time the FMU says it computed up to (its last
    successful time; None if it could not say), ``end`` if it completed the step; only then
    are its outputs of that step the values at ``end`` and the step's row kept."""

    def __init__(self, component: str, start: float, end: float, reached: float | None,
                 how: str):
        self.component, self.start, self.end, self.reached, self.how = (
            component, start, end, reached, how)
        super().__init__(f"{component} ended the simulation in its step to t = "
                         f"{end:.6g} s ({how})")

    @property
    def complete(self) -> bool:
        """Whether the FMU completed the step it asked to end in."""
        import math

        return self.reached is not None and (self.reached >= self.end or math.isclose(
            self.reached, self.end, rel_tol=1e-12, abs_tol=1e-15))

    def sentence(self, rows_end: float) -> str:
        """The summary's reason: who ended the run, when, and where the rows end
        (``rows_end``: the step's end if it completed it, else the communication point
        before that, the last one every component reached)."""
        if self.complete:
            return (f"{self.component} ended the simulation at t = {self.end:.6g} s "
                    f"({self.how} in its step from t = {self.start:.6g} s, which it "
                    "completed); the rows end there")
        got = ("it could not say how far it got" if self.reached is None else
               f"it reached t = {self.reached:.6g} s only")
        return (f"{self.component} ended the simulation in its step from t = "
                f"{self.start:.6g} s to {self.end:.6g} s ({self.how}; {got}); the rows end "
                f"at t = {rows_end:.6g} s, before that step's end")
