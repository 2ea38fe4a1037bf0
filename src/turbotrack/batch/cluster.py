"""The Dask cluster a batch runs on: a ``LocalCluster`` over this machine's cores (one
single-threaded worker process per core asked for), or an existing cluster joined by its
scheduler's address.

To run on several machines: start a scheduler on one (``dask scheduler``, it prints its address,
e.g. ``tcp://10.0.0.5:8786``), a worker on each machine (``dask worker tcp://10.0.0.5:8786
--nthreads 1 --nworkers N``), then ``turbotrack montecarlo ... --scheduler tcp://10.0.0.5:8786``.
Every worker needs turbotrack installed (the same version) and, for a scenario or engine file,
the file at the same path. Results are written by the process that runs ``turbotrack``, so only
it needs the output folder.

A scheduler address is a trust decision (docs/guide/batch.md, "Trust model"): the scheduler and
every worker it admits run turbotrack's tasks and send their results back. An address is
``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (:func:`check_scheduler`); ``tls://`` needs the
certificate options (``--tls-ca-file``, ``--tls-cert``, ``--tls-key``) or Dask's own
``distributed.comm.tls`` configuration, and then authenticates the scheduler and encrypts the
traffic. A batch's client takes results as msgpack only (``plain=True``, :mod:`.results`). The
local cluster listens on 127.0.0.1 only, its dashboard too.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import signal
import sys
from dataclasses import dataclass

from ..errors import ClusterError


SCHEMES = ("tcp", "tls")
_REFUSED_SCHEMES = {
    "inproc": "an in-process address of another Python process",
    "ucx": "UCX is not supported",
    "http": "that is a web address (the dashboard?), not a scheduler's",
    "https": "that is a web address (the dashboard?), not a scheduler's",
    "ws": "websockets are not supported",
    "wss": "websockets are not supported",
}


@dataclass(frozen=True)
class TLSFiles:
    """The certificate files of a ``tls://`` scheduler: the certificate authority that signed
    the cluster's certificates, and this client's certificate and key."""

    ca_file: str | None = None
    cert: str | None = None
    key: str | None = None

    def given(self) -> bool:
        return any((self.ca_file, self.cert, self.key))


def check_scheduler(address, tls: TLSFiles | None = None) -> str | None:
    """``address`` checked (None: a local cluster): ``tcp://HOST:PORT`` or ``tls://HOST:PORT``
    (a bare ``HOST:PORT`` is tcp); ``tls://`` with its three certificate files, regular files,
    or Dask's TLS configuration; certificate files only with ``tls://``. Raises
    :class:`ClusterError` naming the address and what is allowed."""
    tls = tls or TLSFiles()
    if address is None:
        if tls.given():
            raise ClusterError("--tls-ca-file/--tls-cert/--tls-key need a tls:// --scheduler")
        return None
    if not isinstance(address, str) or not address.strip():
        raise ClusterError(
            "--scheduler is empty: give the scheduler's address, tcp://HOST:PORT or "
            "tls://HOST:PORT, or leave it out for a local cluster"
        )
    a = address.strip()
    if any(c.isspace() or ord(c) < 32 for c in a) or len(a) > 300:
        raise ClusterError(f"--scheduler {a[:60]!r} is not an address (tcp://HOST:PORT)")
    scheme, sep, rest = a.partition("://")
    if not sep:
        scheme, rest = "tcp", a
    scheme = scheme.lower()
    if scheme not in SCHEMES:
        why = _REFUSED_SCHEMES.get(scheme, "an unknown protocol")
        raise ClusterError(
            f"--scheduler {a!r}: {scheme}:// is not allowed ({why}); give tcp://HOST:PORT or "
            "tls://HOST:PORT"
        )
    if not _host_port(rest):
        raise ClusterError(
            f"--scheduler {a!r} is not an address: give {scheme}://HOST:PORT (a port in "
            "[1, 65535], e.g. tcp://10.0.0.5:8786)"
        )
    if scheme == "tcp" and tls.given():
        raise ClusterError(
            f"--scheduler {a!r}: certificate options need a tls:// address (tcp:// is neither "
            "authenticated nor encrypted)"
        )
    if scheme == "tls":
        _check_tls(a, tls)
    return f"{scheme}://{rest}"


def _host_port(rest: str) -> bool:
    """Whether ``rest`` (the address after the scheme) is HOST:PORT with a port in [1, 65535]."""
    host, colon, port = rest.rpartition(":")
    host = host.strip("[]")
    return bool(
        colon
        and host
        and port.isdigit()
        and 1 <= int(port) <= 65535
        and "/" not in rest
        and "@" not in rest
    )


def _check_tls(a: str, tls: TLSFiles) -> None:
    """A tls:// address has its three certificate files (regular files) or Dask's TLS
    configuration."""
    if tls.given():
        for opt, path in (
            ("--tls-ca-file", tls.ca_file),
            ("--tls-cert", tls.cert),
            ("--tls-key", tls.key),
        ):
            if not path:
                raise ClusterError(
                    f"--scheduler {a!r}: {opt} is missing (tls:// needs --tls-ca-file, "
                    "--tls-cert and --tls-key)"
                )
            if not os.path.isfile(path):
                raise ClusterError(f"{opt} {path}: no such file (or not a regular file)")
    elif not _dask_tls_configured():
        raise ClusterError(
            f"--scheduler {a!r}: tls:// needs certificates: give --tls-ca-file, --tls-cert "
            "and --tls-key (or set Dask's distributed.comm.tls configuration)"
        )


def _dask_tls_configured() -> bool:
    import dask

    c = dask.config.get("distributed.comm.tls", default={}) or {}
    client = c.get("client", {}) or {}
    return bool(c.get("ca-file") and client.get("cert"))


def _security(address: str, tls: TLSFiles | None):
    """The ``distributed.Security`` of a tls:// address with certificate files (None: Dask's
    configuration decides)."""
    if not address.startswith("tls://") or tls is None or not tls.given():
        return None
    from distributed.security import Security

    return Security(
        tls_ca_file=tls.ca_file,
        tls_client_cert=tls.cert,
        tls_client_key=tls.key,
        require_encryption=True,
    )


class _Quiet(logging.Filter):
    """Drops Dask's own tracebacks for a result refused at deserialization (the batch reports
    the refusal in one line)."""

    def filter(self, record):
        return "deserialize" not in record.getMessage()


@contextlib.contextmanager
def dask_client(
    workers: int,
    scheduler: str | None = None,
    timeout_s: float = 10.0,
    *,
    plain: bool = False,
    tls: TLSFiles | None = None,
):
    """A ``distributed.Client`` on a new LocalCluster of ``workers`` processes (on 127.0.0.1,
    its dashboard too), or on the cluster at ``scheduler`` (checked, :func:`check_scheduler`);
    closed (and the local cluster shut down) on exit. ``plain``: the client deserializes
    msgpack only (a batch's results, :mod:`.results`): a pickle a worker sends is refused."""
    scheduler = check_scheduler(scheduler, tls)
    with _quiet(plain), _client(workers, scheduler, timeout_s, plain, tls) as client:
        yield client


@contextlib.contextmanager
def _quiet(on: bool):
    core_log = logging.getLogger("distributed.protocol.core")
    f = _Quiet()
    if on:
        core_log.addFilter(f)
    try:
        yield
    finally:
        core_log.removeFilter(f)


@contextlib.contextmanager
def _client(workers, scheduler, timeout_s, plain, tls):
    from dask.distributed import Client, LocalCluster

    kw = {"deserializers": ("msgpack",)} if plain else {}
    cluster = None
    try:
        if scheduler:
            sec = _security(scheduler, tls)
            if sec is not None:
                kw["security"] = sec
            client = Client(scheduler, timeout=timeout_s, **kw)
            try:  # a scheduler without workers would take the tasks and never run them
                client.wait_for_workers(1, timeout=timeout_s)
            except (OSError, TimeoutError):
                client.close()
                raise ClusterError(
                    f"the scheduler at {scheduler} has no workers (waited {timeout_s:.0f} s; "
                    f"start some with: dask worker {scheduler} --nthreads 1)"
                ) from None
        elif plain:
            # the scheduler in a process of its own: Dask's protocol lets a worker make the
            # scheduler unpickle what it sends (the type of a result, for one), and
            # LocalCluster's scheduler would be this process
            from distributed.deploy.subprocess import SubprocessCluster

            cluster = SubprocessCluster(
                host="127.0.0.1",  # scheduler and workers: this machine only
                dashboard_address="127.0.0.1:0",  # any free port, this machine only
                n_workers=workers,
                threads_per_worker=1,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster, **kw)
            client.wait_for_workers(1, timeout=max(timeout_s, 300.0))
        else:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",  # scheduler and workers: this machine only
                dashboard_address="127.0.0.1:0",  # any free port, this machine only
                silence_logs=logging.ERROR,
            )
            client = Client(cluster, **kw)
    except (OSError, TimeoutError, ValueError, RuntimeError) as exc:  # Nanny failed to start
        where = f"the scheduler at {scheduler}" if scheduler else "a local cluster"
        raise ClusterError(f"cannot connect to {where}: {exc}") from None
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)


@contextlib.contextmanager
def optional_client(workers: int, scheduler: str | None = None, tls: TLSFiles | None = None):
    """(client, workers) for a study: a Dask client on the cluster at ``scheduler`` (workers: the
    number it has), on a local cluster of ``workers`` processes, or None with one worker (the
    runs in this process). The client takes plain data only (the study's tasks answer through
    :func:`.plain.plain_call`)."""
    if not scheduler and workers <= 1:
        check_scheduler(scheduler, tls)
        yield None, 1
        return
    with dask_client(workers, scheduler, tls=tls, plain=True) as client:
        yield client, len(client.scheduler_info()["workers"]) if scheduler else workers


@contextlib.contextmanager
def interrupt_on_sigterm():
    """Within the block, SIGTERM interrupts like SIGINT (a KeyboardInterrupt in the main
    thread), and neither is lost where Python drops an exception: one that arrives inside a
    finalizer (``__del__``), a gc callback or a weakref callback is sent again a moment later,
    outside it (the finalizer and gc-callback frames are recognised at once; elsewhere the
    dropped KeyboardInterrupt reaches ``sys.unraisablehook``, which sends it again). Before,
    Python's own SIGINT handler raised there and the interrupt was lost: a ``simulate``
    interrupted while numba compiled, when llvmlite's finalizers run all the time, ran on to
    its end and exited 0."""
    import threading

    def _dropping(code) -> bool:
        # Python prints and drops an exception raised in a finalizer or in a gc callback (Dask's
        # GC diagnosis is one)
        if code.co_name == "__del__":
            return True
        return any(
            getattr(getattr(cb, "__func__", cb), "__code__", None) is code for cb in gc.callbacks
        )

    def _again(signum):
        threading.Timer(0.05, os.kill, (os.getpid(), signum)).start()

    def handler(signum, frame):
        f = frame
        while f is not None:
            if _dropping(f.f_code):
                _again(signum)
                return
            f = f.f_back
        exc = KeyboardInterrupt()
        exc.turbotrack_signal = signum  # for the unraisable hook, if it is dropped after all
        raise exc

    def unraisable(u):
        signum = getattr(u.exc_value, "turbotrack_signal", None)
        if isinstance(u.exc_value, KeyboardInterrupt) and signum is not None:
            _again(signum)
            return
        old_hook(u)

    old, old_hook = {}, sys.unraisablehook
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread
        yield
        return
    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        sys.unraisablehook = old_hook
        for sig, h in old.items():
            signal.signal(sig, h)


__all__ = [
    "dask_client",
    "optional_client",
    "interrupt_on_sigterm",
    "check_scheduler",
    "TLSFiles",
    "ClusterError",
]
