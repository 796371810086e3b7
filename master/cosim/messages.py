"""The wording the core's messages share: a close match for a misspelt name, a value as
the file spelled it."""
from __future__ import annotations

import difflib


def close(word: str, choices) -> str:
    """`` (did you mean 'x'?)`` for the choice closest to ``word``, or nothing if none is
    close (difflib's ratio of at least 0.6)."""
    match = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def listed(items, n: int = 4) -> str:
    """The first ``n`` of ``items`` joined, and how many more there are."""
    items = list(items)
    return ", ".join(items[:n]) + (f" and {len(items) - n} more" if len(items) > n else "")


def shown(value) -> str:
    """A value as the YAML file spelled it (true, not True); an integer too long to read
    by its number of digits."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int) and abs(value) >= 10 ** 20:
        return f"an integer of {len(str(abs(value)))} digits"
    return repr(value)


__all__ = ["close", "listed", "shown"]
