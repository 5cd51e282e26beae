"""The native batch dynamics: Pinocchio's ABA and gravity called from the compiled step loop.

``pin.abaInParallel`` is a Python call: each time step pays the interpreter (about 1 us) and
holds the interpreter's lock, so threads cannot share a rollout's work. ``csrc/batch_dynamics.cpp``
calls the same explicit instantiations of Pinocchio's algorithms in the installed
``libpinocchio_default`` through a plain C interface that numba calls directly, so a whole
rollout runs in one compiled call that releases the lock (:mod:`pidga.sim.native_rollout`), and
population chunks run in threads of one process (:func:`pidga.tuning.distributed.thread_pool`).

It is built once per machine and Pinocchio version with the C++ compiler (``$CXX``, else
``c++``/``g++``), Pinocchio's headers from the ``pin`` wheel and Eigen's from ``cmeel-eigen``
(a dependency), into ``$PIDGA_CACHE_DIR`` (default ``~/.cache/pidga``); about 10 s. Every new
model is checked against ``pin.abaInParallel`` on random states before it is used and must agree
bit for bit. Without a compiler, when a check fails, or with ``PIDGA_NATIVE=0``, everything runs
on ``pin.abaInParallel`` as before: the same numbers, without the thread parallelism.
:func:`status` says which and why.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pidga.control.jit_cache import cache_dir

_log = logging.getLogger(__name__)

SOURCE = Path(__file__).with_name("csrc") / "batch_dynamics.cpp"
#: Pinocchio's joint models the native model can hold, by ``shortname()``, and their codes.
KINDS = {
    name: code
    for code, name in enumerate(
        ("RX", "RY", "RZ", "PX", "PY", "PZ", "RUBX", "RUBY", "RUBZ")
        + ("RevoluteUnaligned", "PrismaticUnaligned", "RevoluteUnboundedUnaligned")
    )
}
#: The compile definitions Pinocchio's CMake configuration gives its users.
DEFINES = (
    "NDEBUG",
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
)
_P = ctypes.c_void_p
_I = ctypes.c_int64
#: The C signatures numba calls: ``aba(handle, rows, q, v, tau, a)``, ``gravity(handle, rows, q, g)``.
ABA_TYPE = ctypes.CFUNCTYPE(None, _P, _I, _P, _P, _P, _P)
GRAVITY_TYPE = ctypes.CFUNCTYPE(None, _P, _I, _P, _P)

_STATE: dict[str, Any] = {}
_CHECKED: dict[bytes, bool] = {}
#: Per model object (kept alive here): its arrays and their bytes, read once.
_MODELS: dict[int, tuple[pin.Model, tuple[np.ndarray, ...] | None, bytes | None]] = {}


def enabled() -> bool:
    """Whether rollouts use the native dynamics: built (or buildable) here and not switched
    off with ``PIDGA_NATIVE=0`` or :func:`use`."""
    return _switched_off() is None and _library() is not None


def _switched_off() -> str | None:
    """Why the native dynamics is switched off, or ``None``."""
    if os.environ.get("PIDGA_NATIVE", "1").strip().lower() in ("0", "false", "no", "off"):
        return "PIDGA_NATIVE=0"
    if not _STATE.get("use", True):
        return "switched off in this process"
    return None


def use(flag: bool) -> bool:
    """Switch the native dynamics on or off in this process; returns the previous setting."""
    previous = bool(_STATE.get("use", True))
    _STATE["use"] = bool(flag)
    return previous


def status() -> str:
    """One line: whether the native dynamics is in use, and why not."""
    off = _switched_off()
    if off is not None:
        return f"off ({off})"
    if _library() is None:
        return f"unavailable ({_STATE.get('reason', 'unknown')}); pin.abaInParallel is used instead"
    return f"on ({_STATE['path']})"


def spin_wait() -> Any:
    """``pidga_spin_wait(word_address, seen, seconds) -> 1 | 0`` through ctypes (which releases
    the interpreter's lock during the call): spin until the int64 at the address differs from
    ``seen``, at most ``seconds``."""
    if _library() is None:
        raise RuntimeError("the native batch dynamics is not available")
    return _STATE["spin"]


def functions() -> tuple[Any, Any]:
    """The ctypes function pointers ``(aba, gravity)`` numba's loops call."""
    lib = _library()
    if lib is None:
        raise RuntimeError("the native batch dynamics is not available")
    return _STATE["aba"], _STATE["gravity"]


class NativeBatch:
    """One thread's native copy of a model: the handle the compiled loop passes to the C calls.

    Made by :func:`batch`; freed with the object.
    """

    def __init__(self, handle: int, nq: int, nv: int) -> None:
        self.handle, self.nq, self.nv = handle, nq, nv

    def __del__(self) -> None:
        lib = _STATE.get("lib")
        if lib is not None and getattr(self, "handle", None):
            lib.pidga_batch_free(self.handle)
            self.handle = 0


def batch(model: pin.Model) -> NativeBatch | None:
    """A native copy of ``model``, or ``None`` when the native dynamics is off or unavailable,
    the model has a joint it does not hold, or the copy does not match Pinocchio bit for bit."""
    if not enabled():
        return None
    known = _MODELS.get(id(model))
    if known is None or known[0] is not model:
        arrays = model_arrays(model)
        key = None if arrays is None else b"".join(a.tobytes() for a in arrays)
        if len(_MODELS) >= 256:
            _MODELS.clear()
        known = _MODELS[id(model)] = (model, arrays, key)
    _, arrays, key = known
    if arrays is None or key is None:
        return None
    handle = _new(arrays)
    if handle is None:
        return None
    native = NativeBatch(handle, model.nq, model.nv)
    if key not in _CHECKED:
        _CHECKED[key] = _agrees(native, model)
    return native if _CHECKED[key] else None


def model_arrays(model: pin.Model) -> tuple[np.ndarray, ...] | None:
    """The plain arrays ``pidga_batch_new`` takes, or ``None`` for a joint it does not hold."""
    count = model.njoints - 1
    kinds = np.zeros(count, dtype=np.int64)
    axes = np.zeros((count, 3))
    neutral = pin.neutral(model)
    for i in range(1, model.njoints):
        joint = model.joints[i]
        name = joint.shortname().removeprefix("JointModel")
        if name not in KINDS:
            return None
        kinds[i - 1] = KINDS[name]
        if name.endswith("Unaligned"):  # the axis, read off the motion subspace S = [v; w]
            data = joint.createData()
            joint.calc(data, neutral[joint.idx_q : joint.idx_q + joint.nq])
            motion = np.asarray(data.S, dtype=float).ravel()
            axes[i - 1] = motion[:3] if name.startswith("Prismatic") else motion[3:]
    parents = np.array([model.parents[i] for i in range(1, model.njoints)], dtype=np.int64)
    frames = [model.jointPlacements[i] for i in range(1, model.njoints)]
    placements = np.array([np.r_[m.rotation.ravel(), m.translation] for m in frames]).reshape(count, 12)
    lower = np.tril_indices(3)
    inertias = np.array(
        [
            np.r_[model.inertias[i].mass, model.inertias[i].lever, model.inertias[i].inertia[lower]]
            for i in range(1, model.njoints)
        ]
    ).reshape(count, 10)
    armature = np.ascontiguousarray(model.armature, dtype=float)
    gravity = np.ascontiguousarray(model.gravity.linear, dtype=float)
    return tuple(np.ascontiguousarray(a) for a in (parents, kinds, axes, placements, inertias, armature, gravity))


def _new(arrays: tuple[np.ndarray, ...]) -> int | None:
    lib = _STATE["lib"]
    parents = arrays[0]
    pointers = [a.ctypes.data for a in arrays]
    handle = lib.pidga_batch_new(len(parents), *pointers)
    return int(handle) if handle else None


def _agrees(native: NativeBatch, model: pin.Model, rows: int = 8) -> bool:
    """Whether the native ABA and gravity equal ``pin.abaInParallel``/``rneaInParallel`` bit for
    bit on ``rows`` random states (a guard against a mismatched build)."""
    rng = np.random.default_rng(12345)
    lower = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    upper = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    model_ = model.copy()
    model_.lowerPositionLimit, model_.upperPositionLimit = np.maximum(lower, -10.0), np.minimum(upper, 10.0)
    q = np.ascontiguousarray([pin.randomConfiguration(model_) for _ in range(rows)]).reshape(rows, model.nq)
    v, tau = rng.normal(size=(2, rows, model.nv))
    v, tau = np.ascontiguousarray(v), np.ascontiguousarray(tau)
    expected, expected_g, zeros = (np.zeros((rows, model.nv)) for _ in range(3))
    pool = pin.ModelPool(model, 1)
    pin.abaInParallel(1, pool, q.T, v.T, tau.T, expected.T)
    pin.rneaInParallel(1, pool, q.T, zeros.T, zeros.T, expected_g.T)
    got, got_g = np.zeros((rows, model.nv)), np.zeros((rows, model.nv))
    aba, gravity = functions()
    aba(native.handle, rows, q.ctypes.data, v.ctypes.data, tau.ctypes.data, got.ctypes.data)
    gravity(native.handle, rows, q.ctypes.data, got_g.ctypes.data)
    return bool(np.array_equal(got, expected) and np.array_equal(got_g, expected_g))


# --- building and loading the library -----------------------------------------------------------


def _library() -> ctypes.CDLL | None:
    if "lib" in _STATE:
        return _STATE["lib"]  # type: ignore[no-any-return]
    lib = None
    try:
        try:
            path = _build()
        except _Terminated:  # the compiler and the temporary folder are gone: now end as SIGTERM does
            import signal

            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            raise
        lib = ctypes.CDLL(str(path))
        lib.pidga_batch_new.restype = _P
        lib.pidga_batch_new.argtypes = [_I, _P, _P, _P, _P, _P, _P, _P]
        lib.pidga_batch_free.argtypes = [_P]
        lib.pidga_batch_free.restype = None
        lib.pidga_spin_wait.argtypes = [_P, _I, ctypes.c_double]
        lib.pidga_spin_wait.restype = _I
        _STATE["spin"] = lib.pidga_spin_wait
        _STATE["aba"] = ABA_TYPE(ctypes.cast(lib.pidga_batch_aba, _P).value or 0)
        _STATE["gravity"] = GRAVITY_TYPE(ctypes.cast(lib.pidga_batch_gravity, _P).value or 0)
        _STATE["path"] = str(path)
    except (OSError, BuildError) as exc:
        _STATE["reason"] = str(exc)
        lib = None
    _STATE["lib"] = lib
    return lib


class BuildError(Exception):
    """The native library cannot be built here (no compiler, no headers, a compile error)."""


def _prefix() -> Path:
    """The cmeel prefix the ``pin`` wheel installs into (``include/``, ``lib/``)."""
    here = Path(pin.__file__).resolve()
    for parent in here.parents:
        if (parent / "include" / "pinocchio").is_dir() and (parent / "lib").is_dir():
            return parent
    raise BuildError(f"no Pinocchio headers next to {here}")


def _command(prefix: Path, out: Path) -> list[str]:
    compiler = os.environ.get("CXX") or shutil.which("c++") or shutil.which("g++")
    if not compiler:
        raise BuildError("no C++ compiler (install g++, or set CXX)")
    eigen = [p for p in (prefix / "include" / "eigen3", Path("/usr/include/eigen3")) if (p / "Eigen").is_dir()]
    if not eigen:
        raise BuildError("no Eigen headers (pip install cmeel-eigen)")
    libs = sorted((prefix / "lib").glob("libpinocchio_default.so*"))
    if not libs:
        raise BuildError(f"no libpinocchio_default in {prefix / 'lib'}")
    return [
        compiler,
        "-O3",
        "-std=c++17",
        "-shared",
        "-fPIC",
        *(f"-D{d}" for d in DEFINES),
        f"-I{prefix / 'include'}",
        f"-I{eigen[0]}",
        str(SOURCE),
        "-o",
        str(out),
        f"-L{libs[0].parent}",
        "-lpinocchio_default",
        f"-Wl,-rpath,{libs[0].parent}",
    ]


def _build() -> Path:
    prefix = _prefix()
    probe = _command(prefix, Path("OUT"))
    library = sorted((prefix / "lib").glob("libpinocchio_default.so*"))[0]
    text = SOURCE.read_bytes() + repr(probe).encode() + pin.__version__.encode() + str(library.stat().st_size).encode()
    key = hashlib.sha256(text).hexdigest()[:16]
    folder = cache_dir()
    target = folder / f"batch_dynamics-{key}.so"
    failed = folder / f"batch_dynamics-{key}.failed"
    digest = target.with_suffix(".sha256")
    if target.is_file():
        if _intact(target, digest):
            return target
        # Truncated, foreign or half-copied (a SIGBUS when loaded): away with it, and build again.
        why = "is damaged (its checksum does not match)" if digest.is_file() else "has no checksum (an older pidga)"
        _log.warning("the cached native library %s %s; rebuilding it", target, why)
        for stale in (target, digest):
            stale.unlink(missing_ok=True)
    if failed.is_file():
        reason = failed.read_text(encoding="utf-8").strip()[:300]
        raise BuildError(f"the build failed before: {reason}; delete {failed} to try again")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BuildError(f"cannot write the cache folder {folder}: {exc.strerror}") from None
    _log.info("building the native batch dynamics once (about 10 s; PIDGA_NATIVE=0 skips it)")
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        out = Path(tmp) / target.name
        try:
            done = _compile(_command(prefix, out))
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BuildError(f"the C++ compiler did not run: {exc}") from None
        if done.returncode != 0 or not out.is_file():
            lines = [line for line in done.stderr.splitlines() if "error" in line] or done.stderr.splitlines()[-1:]
            reason = lines[0].strip() if lines else f"exit code {done.returncode}"
            failed.write_text(reason + "\n", encoding="utf-8")
            raise BuildError(f"the C++ build failed: {reason[:300]}")
        # The checksum first, then the library (atomic): a library in the cache always has its checksum.
        checksum = Path(tmp) / digest.name
        checksum.write_text(f"{_sha256(out)} {out.stat().st_size}\n", encoding="utf-8")
        os.replace(checksum, digest)
        os.replace(out, target)  # atomic: a process racing this one loads a whole file or builds its own
    return target


class _Terminated(BaseException):
    """A SIGTERM arrived while the compiler ran."""


def _compile(command: list[str]) -> subprocess.CompletedProcess[str]:
    """Run the compiler; a SIGTERM meanwhile stops it and then this process (the temporary
    folder removed on the way out), rather than leaving the compiler running and the folder
    behind."""
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    old = signal.getsignal(signal.SIGTERM) if main else None

    def stop(signum: int, frame: object) -> None:
        raise _Terminated

    if main and old in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, stop)
    # Its own process group: the driver's children (cc1plus, as, ld) are stopped with it.
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=600)
        return subprocess.CompletedProcess(command, proc.returncode, out, err)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever of the build is left
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
        if main and old in (signal.SIG_DFL, None):
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(library: Path, digest: Path) -> bool:
    """Whether ``library`` is the file pidga built: its size and SHA-256 as written beside it."""
    try:
        want, size = digest.read_text(encoding="utf-8").split()
        return library.stat().st_size == int(size) and _sha256(library) == want
    except (OSError, ValueError):
        return False
