"""The machine-code cache (fmus/native_code, orthoglide.native) and numba's cache of the
model's kernels (orthoglide.numba_cache) as a hostile or unlucky user leaves them, each
case on a copy of the cache (``ORTHOGLIDE_CACHE_DIR``):

- a cache that cannot be written: the run completes on numba, with the same results and
  one line saying why;
- a damaged manifest, seal or numba index, an object file replaced by a FIFO or a
  symbolic link: refused without a traceback or a hang, and built again;
- a folder or a file another user owns, or one its group or others can write: nothing of
  it is loaded (planted code is not run), as ssh refuses such keys;
- a bad ``ORTHOGLIDE_KERNELS``: one line naming it and its values, exit 2.
"""
from __future__ import annotations

import json
import os
import pickle
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import native_code
from conftest import REPO, SCENARIOS, run_cli
from orthoglide import kernel_api, native
from orthoglide.params import Params

#: the session's cache (the conftest built it), copied for each case
SESSION_CACHE = native_code.cache_root()


@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    """A copy of the session's cache (numba's and the machine code), this test's cache."""
    root = tmp_path / "cache"
    shutil.copytree(SESSION_CACHE, root, symlinks=True)
    os.chmod(root, 0o700)
    monkeypatch.setenv("ORTHOGLIDE_CACHE_DIR", str(root))
    monkeypatch.delenv(kernel_api.ENV, raising=False)
    return root


@pytest.fixture()
def short(tmp_path) -> Path:
    """The square, 0.2 s of it (the square from 0.05 s)."""
    text = (SCENARIOS / "square.yaml").read_text()
    text = text.replace("stop_time: 1.75 ", "stop_time: 0.2 ").replace(
        "t_start: 0.5 ", "t_start: 0.05")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    return path


def _run(short: Path, out: Path, root: Path, **env) -> subprocess.CompletedProcess:
    """``run`` of the short square in-process (the model's kernels in the master)."""
    return run_cli("run", str(short), "--mode", "in-process", "--out", str(out),
                   env={"ORTHOGLIDE_CACHE_DIR": str(root), **env})


_TOLD = re.compile(r"the cache (is not trusted|cannot be written)|numba's cache|is damaged")


def _told(done: subprocess.CompletedProcess) -> list[str]:
    """What the process said of the cache: the messages (the console wraps long lines)."""
    text = (done.stdout + "\n" + done.stderr).replace("\n", " ")
    return [m.group(0) for m in _TOLD.finditer(text)]


# -- a cache that cannot be written ---------------------------------------------------------

@pytest.mark.slow
def test_a_cache_that_cannot_be_written_runs_on_numba_with_one_line(tmp_path, cache, short):
    """A file where the machine code's folder goes: the run completes on numba (its own
    cache is readable), its results those of a run on the machine code, one line why."""
    good = _run(short, tmp_path / "good", cache)
    assert good.returncode == 0, good.stderr
    shutil.rmtree(cache / "native")
    (cache / "native").write_text("not a folder")
    done = _run(short, tmp_path / "out", cache)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    assert _told(done) == ["the cache cannot be written"], done.stdout + done.stderr
    assert (tmp_path / "out" / "results.csv").read_bytes() == \
        (tmp_path / "good" / "results.csv").read_bytes()


def test_a_cache_root_that_is_a_file_loads_numbas_kernels_in_memory(tmp_path, monkeypatch):
    """In a process with numba's kernels compiled: no machine code to load or write, the
    kernels are numba's, and origin() says why."""
    (tmp_path / "file").write_text("x")
    monkeypatch.setenv("ORTHOGLIDE_CACHE_DIR", str(tmp_path / "file"))
    monkeypatch.delenv(kernel_api.ENV, raising=False)
    monkeypatch.setattr(kernel_api, "_ORIGIN", [])
    monkeypatch.setattr(kernel_api, "_NO_NUMBA", [])     # a process that may load numba
    said = []
    fns = kernel_api._choose("native", said.append)
    assert kernel_api.origin().startswith("numba ("), kernel_api.origin()
    assert "cannot be written" in kernel_api.origin()
    assert len(said) == 1 and "cannot be written" in said[0], said
    p = Params().to_array()
    assert fns["fkm"](0.01, 0.02, 0.03, p) == native.load(SESSION_CACHE)["fkm"](0.01, 0.02,
                                                                               0.03, p)


@pytest.mark.slow
def test_cache_folders_and_files_are_private(tmp_path, monkeypatch):
    monkeypatch.setenv("ORTHOGLIDE_CACHE_DIR", str(tmp_path / "new" / "cache"))
    old = os.umask(0o002)                # a umask that lets the group write
    try:
        target = native.build()
    finally:
        os.umask(old)
    for path in (tmp_path / "new", tmp_path / "new" / "cache", target.parent, target):
        assert stat.S_IMODE(path.stat().st_mode) == 0o700, path
    for f in target.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f


# -- damage ---------------------------------------------------------------------------------

def _edit_manifest(target: Path, edit) -> None:
    path = target / "manifest.json"
    manifest = json.loads(path.read_text())
    path.write_text(json.dumps(edit(manifest)))


def _kind_changed(manifest):
    entry = manifest["entries"]["fkm"]
    entry["args"][0] = "int64"          # an argument kind: a float passed as an integer
    return manifest


@pytest.mark.parametrize("edit", [
    _kind_changed,
    lambda m: {"entries": list(m["entries"])},                  # a list where a dict goes
    lambda m: {**m, "entries": {k: 5 for k in m["entries"]}},   # numbers for entries
    lambda m: [],
    lambda m: {**m, "libc": ["system"]},
], ids=["argument-kind", "entries-list", "entries-numbers", "a-list", "libc"])
def test_a_damaged_manifest_is_refused(cache, edit):
    _edit_manifest(native.folder(), edit)
    with pytest.raises(native.CacheDamaged, match="damaged"):
        native.load()


@pytest.mark.slow
def test_a_damaged_manifest_is_built_again_and_gives_the_same_results(cache):
    """An argument kind edited (it changed results by 5e-10, silently): built again."""
    target = native.folder()
    _edit_manifest(target, _kind_changed)
    assert native.build() == target
    p = Params().to_array()
    assert native.load()["fkm"](0.011, 0.0, 0.0, p) == \
        native.load(SESSION_CACHE)["fkm"](0.011, 0.0, 0.0, p)


def test_a_missing_or_wrong_seal_is_refused(cache):
    target = native.folder()
    (target / "manifest.sha256").write_text("0" * 64)
    with pytest.raises(native.CacheDamaged, match="damaged.*seal"):
        native.load()
    (target / "manifest.sha256").unlink()
    with pytest.raises(native.CacheDamaged, match="damaged.*manifest.sha256 is missing"):
        native.load()


_LOAD = "from orthoglide import native; native.load(); print('loaded')"


def _load_in_child(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "ORTHOGLIDE_CACHE_DIR": str(root)}
    return subprocess.run([sys.executable, "-c", _LOAD], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=60)


@pytest.mark.parametrize("special", ["fifo", "symlink", "folder"])
def test_an_object_file_that_is_not_a_regular_file_is_refused_without_hanging(cache,
                                                                              special):
    target = native.folder()
    obj = target / "fkm.o"
    code = obj.read_bytes()
    obj.unlink()
    if special == "fifo":
        os.mkfifo(obj)
    elif special == "symlink":
        (cache / "elsewhere.o").write_bytes(code)
        obj.symlink_to(cache / "elsewhere.o")
    else:
        obj.mkdir()
    try:
        done = _load_in_child(cache)
    except subprocess.TimeoutExpired:
        pytest.fail("loading the machine code hangs on a FIFO")
    assert done.returncode == 1 and "loaded" not in done.stdout
    assert "CacheDamaged" in done.stderr and "fkm.o is not a regular file" in done.stderr


_NUMBA_FKM = ("from orthoglide import kernels, params; "
              "print(repr(kernels.fkm(0.01, 0.02, 0.03, params.Params().to_array())))")


def _numba_in_child(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "ORTHOGLIDE_CACHE_DIR": str(root)}
    return subprocess.run([sys.executable, "-c", _NUMBA_FKM], capture_output=True,
                          text=True, cwd=REPO, env=env, timeout=300)


def _fkm_indexes(root: Path) -> list[Path]:
    """numba's index of the kernel fkm, of each source text the cache holds one for."""
    found = sorted((root / "numba").glob("kernels-*/kernels.fkm-*.nbi"))
    assert found
    return found


@pytest.mark.slow
def test_a_damaged_numba_index_is_cleared_and_compiled_again(cache):
    good = _numba_in_child(cache)
    assert good.returncode == 0, good.stderr
    for index in _fkm_indexes(cache):
        index.write_bytes(index.read_bytes()[:40] + b"\x00garbage" * 8)
    done = _numba_in_child(cache)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout == good.stdout
    assert "Traceback" not in done.stderr
    assert _told(done) == ["numba's cache", "is damaged"], done.stderr
    again = _numba_in_child(cache)            # the index written again, and sound
    assert again.returncode == 0 and again.stdout == good.stdout
    assert _told(again) == []


# -- trust ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def two_functions():
    """Two numba functions of one float, the genuine one and a planted one."""
    from numba import njit, types

    @njit
    def genuine(x):
        return x + 1.0

    @njit
    def planted(x):
        return x + 666.0

    return {"f": (genuine, (types.float64,))}, {"f": (planted, (types.float64,))}


def _planted(root: Path, two_functions) -> Path:
    """A folder of the cache holding the planted function's machine code, made by our own
    build (its hashes and seal as sound as ours): what another user could write."""
    genuine, planted = two_functions
    target = root / "native" / "f-test"
    native_code.build(target, genuine)
    assert native_code.load(target, ["f"])["f"](1.0) == 2.0
    shutil.rmtree(target)
    evil = root.with_name("attacker")
    native_code.build(evil / "native" / target.name, planted, evil)
    shutil.copytree(evil / "native" / target.name, target)
    return target


@pytest.mark.parametrize("where", ["folder", "native", "root", "object", "manifest"])
def test_machine_code_others_can_write_is_not_loaded(cache, two_functions, where):
    target = _planted(cache, two_functions)
    path = {"folder": target, "native": target.parent, "root": cache,
            "object": target / "f.o", "manifest": target / "manifest.json"}[where]
    os.chmod(path, 0o777 if path.is_dir() else 0o666)
    with pytest.raises(native_code.NativeError, match="not trusted.*writable by others"):
        native_code.load(target, ["f"])
    with pytest.raises(native_code.NativeError, match="not trusted"):
        native_code.build(target, two_functions[0])      # nor written into
    os.chmod(path, 0o770 if path.is_dir() else 0o660)
    with pytest.raises(native_code.NativeError, match="not trusted.*writable by its group"):
        native_code.load(target, ["f"])


def test_machine_code_another_user_owns_is_not_loaded(cache, two_functions, monkeypatch):
    target = _planted(cache, two_functions)
    me = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: me + 4242)
    with pytest.raises(native_code.NativeError, match=f"not trusted.*owned by uid {me}"):
        native_code.load(target, ["f"])


@pytest.mark.slow
def test_an_untrusted_cache_runs_on_numba_with_one_line(tmp_path, cache, short):
    """The kernels' folder writable by others: the run does not load it, runs on numba,
    with the results of the machine code and one line saying why."""
    good = _run(short, tmp_path / "good", cache)
    assert good.returncode == 0, good.stderr
    target = native.folder()
    os.chmod(target, 0o777)
    done = _run(short, tmp_path / "out", cache)
    assert done.returncode == 0, done.stderr[-3000:]
    assert _told(done) == ["the cache is not trusted"], done.stdout + done.stderr
    assert "writable by others" in done.stderr and "writable by others" not in done.stdout
    assert (tmp_path / "out" / "results.csv").read_bytes() == \
        (tmp_path / "good" / "results.csv").read_bytes()
    assert stat.S_IMODE(target.stat().st_mode) == 0o777     # left as it was found


def test_a_process_without_numba_builds_in_a_private_folder_where_the_cache_is_untrusted(
        cache, monkeypatch):
    """A pythonfmu FMU's process (numba kept out) on an untrusted cache: the machine code
    is built by a process of its own into a fresh private folder, loaded, the folder
    removed."""
    os.chmod(native.folder(), 0o777)
    monkeypatch.setattr(kernel_api, "_ORIGIN", [])
    monkeypatch.setattr(kernel_api, "_NO_NUMBA", ["a test"])
    seen = {}

    def child(env, root):                # what `python -m orthoglide.native` writes there
        seen.update(root=root, mode=stat.S_IMODE(root.stat().st_mode),
                    env=env["ORTHOGLIDE_CACHE_DIR"])
        shutil.copytree(SESSION_CACHE / "native", root / "native")
        return native.load(root)

    monkeypatch.setattr(kernel_api, "_build_in_child", child)
    fns = kernel_api._choose("native")
    assert seen["env"] == str(seen["root"]) and seen["mode"] == 0o700
    assert not seen["root"].exists()
    assert "private folder: the cache is not trusted" in kernel_api.origin()
    p = Params().to_array()
    assert fns["fkm"](0.01, 0.0, 0.0, p) == native.load(SESSION_CACHE)["fkm"](0.01, 0.0, 0.0, p)


class _Planted:
    """A pickle that, loaded, writes a file: code another user plants in numba's cache."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.slow
def test_numbas_cache_others_can_write_is_not_loaded(tmp_path, cache):
    """numba's cache index is a pickle: one in a folder others can write is not loaded
    (its code would run), the kernel is compiled in memory, one line says why."""
    import numba

    good = _numba_in_child(cache)
    marker = tmp_path / "planted-code-ran"
    indexes = _fkm_indexes(cache)
    for index in indexes:
        index.write_bytes(pickle.dumps(numba.__version__) + pickle.dumps(_Planted(marker)))
        os.chmod(index.parent, 0o777)
    done = _numba_in_child(cache)
    assert not marker.exists(), "the planted pickle was loaded"
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout == good.stdout
    assert _told(done) == ["numba's cache", "the cache is not trusted"], done.stderr
    for index in indexes:
        os.chmod(index.parent, 0o700)
        os.chmod(index, 0o666)                # the file itself writable by others
    done = _numba_in_child(cache)
    assert not marker.exists(), "the planted pickle was loaded"
    assert done.returncode == 0 and done.stdout == good.stdout, done.stderr[-2000:]


# -- ORTHOGLIDE_KERNELS ----------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["in-process", "fmu"])
def test_a_bad_kernels_choice_is_one_line_exit_2(tmp_path, short, mode):
    done = run_cli("run", str(short), "--mode", mode, "--out", str(tmp_path / "out"),
                   env={kernel_api.ENV: "warp"})
    assert done.returncode == 2, (done.stdout, done.stderr[-2000:])
    lines = done.stderr.strip().splitlines()
    assert lines == ["error: ORTHOGLIDE_KERNELS: 'warp': expected auto, native or numba"], \
        done.stderr[-2000:]
    assert not (tmp_path / "out").exists()                  # nothing written


def test_a_bad_kernels_choice_is_the_apis_input_error(short, monkeypatch):
    from master import api
    from master.cosim.errors import InputError

    monkeypatch.setattr(kernel_api, "_ORIGIN", [])
    monkeypatch.setenv(kernel_api.ENV, "warp")
    out = short.parent / "api_out"
    with pytest.raises(InputError, match="ORTHOGLIDE_KERNELS: 'warp': expected auto"):
        api.run(short, mode="in-process", out=out)
    assert not out.exists()
