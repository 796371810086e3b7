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
