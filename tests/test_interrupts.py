"""Interrupting a mission (docs/mission.md, "Interrupting a mission"): SIGINT and SIGTERM stop it at a
chunk boundary, with exit status 128 + signum, and ``--resume`` then gives the uninterrupted run's maps.

The signals are real ones, sent to the installed console script in a subprocess once the run has
committed at least one chunk (its ``-vv`` log says so); every comparison with the uninterrupted run is
exact (``numpy.array_equal``): a resumed mission recomputes the chunks it had not committed with the
same code on the same inputs, so the bits must be the same.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import h5py
import healpy as hp
import numpy as np
import pytest
from cli_runs import child_env, run_main, script, set_args

from gsc_harmonic.pipeline.mission import MISSION_FILE, PARTIAL_FILE, MissionInterrupted
from gsc_harmonic.pipeline.mission import stream as stream_module
from gsc_harmonic.pipeline.mission.interrupts import deferred_interrupts

#: a tiny mission of many short chunks (one 10-min period of 600 samples x 4 detectors each, ~10-50 ms
#: on the 2-core machine), so that a signal sent after the first commit lands well before the end
N_PERIODS = 60
SETTINGS = ('scan.preset="planck"', "scan.sample_rate_hz=1.0", "scan.pointing_period_s=600.0",
            f"scan.mission_days={N_PERIODS * 600 / 86400!r}", "mission.chunk_periods=1", 'beam.pattern="schematic"',
            "sky.nside=32", "engine.lmax=[16,16,16]", "engine.kmax=[2,4,4]", "output.nside=8",
            "mission.ring_set_reuse=false")
COMMITTED = re.compile(r"chunk (\d+)/(\d+) committed")


def _settings(nthreads: int) -> tuple[str, ...]:
    return (*SETTINGS, f"engine.nthreads={nthreads}")


_REFERENCE: dict[tuple[str, ...], Path] = {}


def _reference(tmp_path_factory, settings: tuple[str, ...]) -> Path:
    """The uninterrupted mission's output directory (made once per session and settings: the thread
    count is among them, since the interpolation's last bits depend on it, docs/mission.md)."""
    if settings not in _REFERENCE:
        out = tmp_path_factory.mktemp("reference") / "out"
        assert run_main(["-q", "run", "--out", str(out), *set_args(settings)]) == 0
        _REFERENCE[settings] = out
    return _REFERENCE[settings]


def _datasets(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


def _assert_same_mission(a: Path, b: Path) -> None:
    """Every dataset of mission.h5 and every column of maps.fits equal, bit for bit."""
    da, db = _datasets(a / MISSION_FILE), _datasets(b / MISSION_FILE)
    assert da.keys() == db.keys() and {"maps/coadd/far", "signal/LFI27M/main", "state/sum"} <= da.keys()
    for name in da:
        assert np.array_equal(da[name], db[name], equal_nan=True), name
    ma = hp.read_map(a / "maps.fits", field=None, dtype=None)
    mb = hp.read_map(b / "maps.fits", field=None, dtype=None)
    assert len(ma) == len(mb) == 3 * 3 + 1  # I, Q, U of three regions and the hits
    for x, y in zip(ma, mb):
        assert np.array_equal(x, y)


class _Child:
    """The console script in a subprocess; a thread collects its stderr and notes each committed chunk."""

    def __init__(self, cmd: list[str]) -> None:
        self.proc = subprocess.Popen(cmd, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.committed = 0
        self.n_chunks = 0
        self._seen = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:  # universal newlines: tqdm's "\r" ends a line too
            m = COMMITTED.search(line)
            with self._seen:
                self.lines.append(line)
                if m:
                    self.committed, self.n_chunks = int(m.group(1)), int(m.group(2))
                    self._seen.notify_all()
        with self._seen:
            self._seen.notify_all()

    def wait_for_commit(self, k: int, timeout: float = 120.0) -> None:
        with self._seen:
            ok = self._seen.wait_for(lambda: self.committed >= k or self.proc.poll() is not None, timeout)
        if not ok or self.committed < k:
            self.proc.kill()
            pytest.fail(f"no chunk {k} committed (rc {self.proc.wait()}):\n{''.join(self.lines)[-3000:]}")

    def finish(self, timeout: float = 60.0) -> tuple[int, str]:
        rc = self.proc.wait(timeout)
        self._reader.join(timeout)
        self.proc.stdout.close()
        return rc, "".join(self.lines)


def _interrupt(out: Path, nthreads: int, signum: int, repeats: int = 1, after: int = 1,
               launcher: tuple[str, ...] = ()) -> tuple[int, str, int, int]:
    """Run the mission, send ``signum`` ``repeats`` times once ``after`` chunks are committed; (rc, stderr,
    chunks committed when the signal was sent, chunks_done of the partial file)."""
    child = _Child([*launcher, *script(), "-vv", "run", "--out", str(out), *set_args(_settings(nthreads))])
    child.wait_for_commit(after)
    seen = child.committed
    assert seen < child.n_chunks - 10, "the mission ran too fast to be interrupted in the middle"
    for _ in range(repeats):
        child.proc.send_signal(signum)
        time.sleep(0.01)
    rc, err = child.finish()
    assert not (out / MISSION_FILE).exists(), "the mission ran to its end"
    with h5py.File(out / PARTIAL_FILE, "r") as f:  # readable: nothing half-written
        done, complete = int(f.attrs["chunks_done"]), bool(f.attrs["complete"])
        assert int(f.attrs["n_chunks"]) == child.n_chunks
    assert not complete
    return rc, err, seen, done


def _assert_clean_stop(err: str) -> None:
    assert "Traceback" not in err and "Exception ignored" not in err, err[-3000:]
    assert "interrupted" in err and "--resume" in err


# ------------------------------------------------------------------ Ctrl-C to the console script
@pytest.mark.parametrize("nthreads", [1, 2])
def test_ctrl_c_exits_130_at_a_chunk_boundary_and_resume_gives_the_same_maps(tmp_path, tmp_path_factory, nthreads):
    out = tmp_path / "cut"
    rc, err, seen, done = _interrupt(out, nthreads, signal.SIGINT)
    assert rc == 130, err[-3000:]
    _assert_clean_stop(err)
    # the chunk in progress when the signal came is committed, then the run stops: the stderr
    # reader may lag a few chunks behind the run, never ahead of it
    assert seen <= done < seen + 10
    assert run_main(["-q", "run", "--out", str(out), "--resume", *set_args(_settings(nthreads))]) == 0
    _assert_same_mission(_reference(tmp_path_factory, _settings(nthreads)), out)


# ------------------------------------------------------------------ a signal inside the commit step
#: five one-period chunks: enough for a signal in chunk 1's commit and a boundary after it
SMALL = (*(s for s in SETTINGS if "mission_days" not in s), f"scan.mission_days={5 * 600 / 86400!r}",
         "engine.nthreads=1")


@pytest.mark.parametrize("signum, repeats, status", [(signal.SIGINT, 1, 130), (signal.SIGTERM, 3, 143)],
                         ids=["sigint", "sigterm-x3"])
def test_signals_during_a_commit_let_it_finish_and_stop_at_the_next_boundary(tmp_path, tmp_path_factory, monkeypatch,
                                                                            signum, repeats, status):
    # the signal lands inside commit_chunk (where an exception could leave a half-written HDF5
    # file): the commit must complete, and the run stop before chunk 2, with 128 + signum
    real = stream_module.commit_chunk

    def commit_with_signals(f, state, chunk, c):
        if c == 1:
            for _ in range(repeats):
                os.kill(os.getpid(), signum)
        return real(f, state, chunk, c)

    monkeypatch.setattr(stream_module, "commit_chunk", commit_with_signals)
    assert run_main(["-q", "run", "--out", str(tmp_path / "cut"), *set_args(SMALL)]) == status
    with h5py.File(tmp_path / "cut" / PARTIAL_FILE, "r") as f:
        assert int(f.attrs["chunks_done"]) == 2 and not f.attrs["complete"]  # chunk 1 whole, chunk 2 not started
    monkeypatch.setattr(stream_module, "commit_chunk", real)
    assert run_main(["-q", "run", "--out", str(tmp_path / "cut"), "--resume", *set_args(SMALL)]) == 0
    _assert_same_mission(_reference(tmp_path_factory, SMALL), tmp_path / "cut")


# ------------------------------------------------------------------ the MPI end-of-run handshake
class _Request:
    def __init__(self, entry):
        self.entry = entry

    def wait(self):
        return None


class _Mailboxes:
    """Two ranks' point-to-point messages in one process (the mpi4py calls the protocol uses).

    ``send`` returns only once the message is received (MPI_Ssend, the strictest a standard
    send may be: a protocol that cannot deadlock under it cannot deadlock under MPI), ``isend``
    at once; ``recv`` without a tag takes the first message from ``source`` (MPI_ANY_TAG).
    """

    def __init__(self):
        self.boxes = {0: [], 1: []}
        self.cond = threading.Condition()

    def rank(self, r):
        box = self

        class Comm:
            def isend(self, obj, dest, tag):
                entry = (r, tag, obj)
                with box.cond:
                    box.boxes[dest].append(entry)
                    box.cond.notify_all()
                return _Request(entry)

            def send(self, obj, dest, tag):
                entry = self.isend(obj, dest, tag).entry
                with box.cond:  # until received
                    assert box.cond.wait_for(lambda: all(e is not entry for e in box.boxes[dest]), 10), "deadlock"

            def _match(self, source, tag):
                for i, (s, t, _) in enumerate(box.boxes[r]):
                    if s == source and (tag is None or t == tag):
                        return i
                return None

            def Iprobe(self, source, tag):
                with box.cond:
                    return self._match(source, tag) is not None

            def recv(self, source, tag=None):  # tag None: any tag, in the order sent
                with box.cond:
                    assert box.cond.wait_for(lambda: self._match(source, tag) is not None, 10), "deadlock"
                    obj = box.boxes[r].pop(self._match(source, tag))[2]
                    box.cond.notify_all()
                    return obj

        return Comm()


def test_rank_0_stop_reaches_a_worker_at_its_next_chunk_and_no_send_is_left_blocked():
    box = _Mailboxes()
    sent, result = [], {}
    end_tag = 1000

    def worker_chunks():  # rank 1's chunks 1, 3, 5, ...: it would go on for 500 chunks
        for c in range(1, end_tag, 2):
            sent.append(c)
            yield c, f"chunk {c}"

    worker = threading.Thread(target=lambda: result.update(end=stream_module._serve_chunks(
        box.rank(1), worker_chunks(), end_tag)))
    worker.start()
    rank0 = box.rank(0)
    assert rank0.recv(source=1, tag=1) == "chunk 1"  # rank 0 committed chunks 0 and 1, then a signal came
    stream_module._end_workers(rank0, 2, end_tag, MissionInterrupted(signal.SIGTERM))
    worker.join(10)
    assert not worker.is_alive()
    assert result["end"] == (signal.SIGTERM, None)
    # the worker looks for the end message after each chunk it sends; rank 0 drained the rest
    assert len(sent) <= 3 and box.boxes == {0: [], 1: []}


def test_an_error_on_rank_0_ends_the_worker_with_its_text():
    box = _Mailboxes()
    result = {}
    worker = threading.Thread(target=lambda: result.update(end=stream_module._serve_chunks(
        box.rank(1), (c for c in [(1, "chunk 1")]), 4)))
    worker.start()
    stream_module._end_workers(box.rank(0), 2, 4, OSError("disk full"))
    worker.join(10)
    assert result["end"] == (0, "OSError: disk full") and box.boxes == {0: [], 1: []}


# ------------------------------------------------------------------ the context manager alone
def test_deferred_signals_are_recorded_and_raised_only_by_check():
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with deferred_interrupts() as interrupts:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(100):  # the handlers run between bytecodes: give them some
            time.sleep(0)
        assert interrupts.pending() == signal.SIGINT and interrupts.count == 2  # the first is kept
        with pytest.raises(MissionInterrupted) as stop:
            interrupts.check()
        assert isinstance(stop.value, KeyboardInterrupt) and stop.value.exit_status == 130
        assert interrupts.pending() is None
        interrupts.check()  # nothing left: no exception
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_a_signal_still_pending_is_raised_on_leaving_and_sigterm_gives_143():
    with pytest.raises(MissionInterrupted) as stop, deferred_interrupts():
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(100):
            time.sleep(0)
    assert stop.value.signum == signal.SIGTERM and stop.value.exit_status == 143
    with deferred_interrupts() as interrupts:  # clear(): leaving does not raise
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(100):
            time.sleep(0)
        assert interrupts.clear() == signal.SIGINT


def test_outside_the_main_thread_nothing_is_installed():
    seen = {}

    def body():
        with deferred_interrupts() as interrupts:
            seen["active"] = interrupts.active
            seen["handler"] = signal.getsignal(signal.SIGINT)

    before = signal.getsignal(signal.SIGINT)
    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == {"active": False, "handler": before}
