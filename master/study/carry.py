"""Runs that carry their files (issue 26, item 1): a study's workers need not see the
client's folders.

A run goes to a Dask worker as its scenario's dict (``base`` files merged, so resolved on
the client) and the scenario's path, which only names it in messages. What the dict names
by path goes with it by content: other tools' FMU files and the CSV files of input series
(:func:`master.cosim.scenario.named_files`, found as the checker finds them) and, in FMU
mode, the FMUs this client built for the study (:meth:`master.library.Orthoglide.built`),
which the workers run as they are rather than build their own (another compiler, another
fallback could make other files).

The files travel in a Dask worker plugin (:class:`Files`): ``client.register_plugin`` hands
it to every worker, and the scheduler keeps it for the workers that join later or that a
nanny restarts, so a study survives the loss of any worker. Each file is written once per
worker, into the worker's own local directory (``dask worker --local-directory``), under
``orthoglide-files/<sha256>/<name>`` (our FMUs under ``orthoglide-files/fmus-<sha256 of the
set>/`` in the layout their library reads), by a rename, so a worker that dies mid-write
leaves no half file; a batch (:func:`master.study.sweep.run_batch`) rewrites its runs' file
keys to those copies (:func:`localise`). Not ``client.upload_file``, which keys files by
their base name and imports them, nor ``client.scatter``, whose data is lost with the
worker that holds it.

The plugin holds every file in memory on the scheduler: a study of FMUs of some tens of MB
is fine; one of gigabytes is not what this is for.
"""
from __future__ import annotations

import copy
import hashlib
import os
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from master.cosim import kinds, scenario
from master.cosim.errors import InputError, MasterError

#: the folder, in a worker's local directory, that holds the files studies sent it
ROOT = "orthoglide-files"


def _plugin_base():
    from distributed.diagnostics.plugin import WorkerPlugin

    return WorkerPlugin


class Files(_plugin_base()):
    """The files of a study, written into each worker's local directory as it joins.

    ``data``: the bytes of each file by sha256; ``files``: (sha256, path under
    :data:`ROOT`) pairs, a file under each name it is used by."""

    def __init__(self, data: dict[str, bytes], files: list[tuple[str, str]]) -> None:
        self.data = data
        self.files = files

    def setup(self, worker=None) -> None:
        root = (Path(worker.local_directory) if worker is not None else here()) / ROOT
        for sha, rel in self.files:
            path = root / rel
            if path.is_file():
                continue                 # written by a rename: there whole, or not at all
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}")
            data = self.data[sha]
            if hashlib.sha256(data).hexdigest() != sha:
                raise MasterError(f"{rel}: the bytes received do not have the sha256 sent")
            tmp.write_bytes(data)
            os.replace(tmp, path)


@dataclass
class Carried:
    """What a study's runs take to the workers (:func:`pack`)."""

    #: the worker plugin, None if the runs name no file and no FMU of ours is sent
    plugin: Files | None
    #: the plugin's name on the scheduler (one per study)
    name: str
    #: per run, (key path, file under :data:`ROOT`) for each file its dict names
    subs: list[tuple[tuple[tuple[str, ...], str], ...]] = field(default_factory=list)
    #: the folder under :data:`ROOT` holding our FMUs, None if none is sent
    fmu_dir: str | None = None
    #: how many files, and bytes, the plugin carries
    n_files: int = 0
    n_bytes: int = 0


def pack(runs, mode: str, fmu_dir: Path, pairs=()) -> Carried:
    """The files ``runs`` (:class:`master.study.sweep.Run`) need on a worker, by content:
    those their dicts name and, in FMU mode, the FMUs of ``pairs`` ((kind, flavour)) built
    in ``fmu_dir``. InputError naming the run's key if a file cannot be read here."""
    data: dict[str, bytes] = {}
    files: dict[str, str] = {}                 # path under ROOT -> sha256
    read: dict[Path, str] = {}

    def add(path: Path, where: str) -> str:
        if path not in read:
            try:
                blob = path.read_bytes()
            except OSError as exc:
                raise InputError(f"{where}: {path}: cannot read it ({exc.strerror or exc}), "
                                 "so it cannot be sent to the workers") from None
            read[path] = hashlib.sha256(blob).hexdigest()
            data.setdefault(read[path], blob)
        return read[path]

    subs = []
    for run in runs:
        mine = []
        for loc, path in scenario.named_files(run.raw, Path(run.path)):
            sha = add(path, f"{run.path}: {'.'.join(loc)}")
            rel = f"{sha}/{path.name}"
            files[rel] = sha
            mine.append((loc, rel))
        subs.append(tuple(mine))
    ours = None
    if mode == "fmu" and pairs:
        laid: dict[str, str] = {}
        for lib in _libraries(pairs):
            built = getattr(lib, "built", None)
            if built is None:
                continue                         # a library that cannot say: workers build
            mine_pairs = [(k, f) for k, f in pairs if kinds.library_of(k) is lib]
            for path in built(mine_pairs, Path(fmu_dir)):
                rel = path.relative_to(fmu_dir).as_posix()
                laid[rel] = add(path, f"{fmu_dir}: {rel}")
        if laid:
            digest = hashlib.sha256("".join(f"{r}\0{s}\n" for r, s in sorted(laid.items()))
                                    .encode()).hexdigest()
            ours = f"fmus-{digest}"
            files.update({f"{ours}/{r}": s for r, s in laid.items()})
    name = f"orthoglide-files-{uuid.uuid4().hex}"
    if not files:
        return Carried(None, name, subs)
    plugin = Files(data, sorted((s, r) for r, s in files.items()))
    return Carried(plugin, name, subs, ours, len(data), sum(len(b) for b in data.values()))


def _libraries(pairs) -> list:
    out = []
    for kind, _ in sorted(pairs, key=lambda kf: (kf[0], kf[1] or "")):
        lib = kinds.library_of(kind)
        if lib is not None and lib not in out:
            out.append(lib)
    return out


def here() -> Path:
    """This worker's local directory (the current folder outside a worker)."""
    try:
        from distributed import get_worker

        return Path(get_worker().local_directory)
    except (ImportError, ValueError):
        return Path.cwd()


def ready(name: str | None) -> Path:
    """The folder under which this worker holds study ``name``'s files, made sure of: the
    plugin's setup is run again if a file is missing (idempotent), MasterError if this
    worker never received the plugin."""
    root = here() / ROOT
    if name is None:
        return root
    from distributed import get_worker

    plugin = get_worker().plugins.get(name)
    if plugin is None:
        raise MasterError(f"this worker did not receive the study's files (worker plugin "
                          f"{name})")
    if any(not (root / rel).is_file() for _, rel in plugin.files):
        plugin.setup(get_worker())
    return root


def localise(raw: dict, subs, root: Path) -> dict:
    """``raw`` with each file key of ``subs`` pointing at this worker's copy under
    ``root``."""
    if not subs:
        return raw
    out = copy.deepcopy(raw)
    for loc, rel in subs:
        node = out
        for k in loc[:-1]:
            node = node[k]
        node[loc[-1]] = str(root / rel)
    return out


def given(fmu_dir: Path) -> None:
    """Have this process run the FMUs in ``fmu_dir`` as they are (each library that can:
    :meth:`master.library.Orthoglide.run_as_given`)."""
    for lib in kinds.libraries():
        mark = getattr(lib, "run_as_given", None)
        if mark is not None:
            mark(fmu_dir)


__all__ = ["Files", "Carried", "pack", "ready", "localise", "given", "ROOT"]
