"""Threaded compression of HDF5 chunks: what HDF5's own filters read back must be what was written."""
import zlib
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np
import pytest

from gsc_harmonic.io.hdf5_chunks import chunk_pipeline, write_1d


@pytest.fixture(scope="module")
def pool():
    with ThreadPoolExecutor(2) as p:
        yield p


@pytest.mark.parametrize("dtype, shuffle, level", [(np.float32, True, 1), (np.float64, False, 4),
                                                   (np.float32, False, None)])
def test_direct_chunks_read_back_through_hdf5_filters(tmp_path, pool, dtype, shuffle, level, monkeypatch):
    """Whole chunks go through our encoding and ``write_direct_chunk``, the rest through HDF5; the file reads back.

    ``level`` None: a chunked dataset without filters (the chunk's bytes as they are).
    """
    import gsc_harmonic.io.hdf5_chunks as hc

    encoded = []  # start of every chunk encoded by our pipeline rather than HDF5's
    real = hc._encode
    monkeypatch.setattr(hc, "_encode", lambda block, *a: encoded.append(block[0]) or real(block, *a))
    rng = np.random.default_rng(5)
    data = np.cumsum(rng.normal(size=1050))  # float64, cast on write like an ordinary assignment
    filters = {} if level is None else dict(compression="gzip", compression_opts=level, shuffle=shuffle)
    with h5py.File(tmp_path / "a.h5", "w") as f:
        ds = f.create_dataset("x", shape=(1050,), dtype=dtype, chunks=(100,), fillvalue=np.nan, **filters)
        assert chunk_pipeline(ds) == (shuffle, level)
        # unaligned start and end (partial chunks the ordinary way), whole chunks directly,
        # then the rest including the dataset's short last chunk
        write_1d(ds, 37, data[37:812], pool)
        write_1d(ds, 0, data[:37], pool)
        write_1d(ds, 812, data[812:], pool)
        # the whole chunks [100, 800) of the first write and [900, 1000) of the last went through
        # write_direct_chunk; the partial ones (and the short last chunk) through HDF5
        assert sorted(encoded) == sorted(data[np.r_[100:800:100, 900]])
        # a chunk's stored bytes are a zlib stream of the (shuffled) values (HDF5's deflate format),
        # or the values themselves
        mask, raw = ds.id.read_direct_chunk((200,))
        assert mask == 0
    with h5py.File(tmp_path / "a.h5", "r") as f:
        back = f["x"][()]
    np.testing.assert_array_equal(back, data.astype(dtype))  # bit for bit: a lossless pipeline
    import zlib
    values = np.frombuffer(raw if level is None else zlib.decompress(raw), dtype=np.uint8)
    if shuffle:
        values = values.reshape(np.dtype(dtype).itemsize, -1).T.copy()
    np.testing.assert_array_equal(values.view(dtype).ravel(), data[200:300].astype(dtype))


def test_no_filter_takes_the_direct_path_without_a_pool(tmp_path, monkeypatch):
    import gsc_harmonic.io.hdf5_chunks as hc

    encoded = []
    real = hc._encode
    monkeypatch.setattr(hc, "_encode", lambda block, *a: encoded.append(block[0]) or real(block, *a))
    data = np.arange(350.0)
    with h5py.File(tmp_path / "d.h5", "w") as f:
        plain = f.create_dataset("plain", shape=(350,), dtype=np.float32, chunks=(100,))
        gz = f.create_dataset("gz", shape=(350,), dtype=np.float32, chunks=(100,), compression="gzip")
        write_1d(plain, 0, data)
        assert encoded == [0.0, 100.0, 200.0]  # the three whole chunks, directly
        write_1d(gz, 0, data)  # no pool: HDF5 compresses
        assert len(encoded) == 3
        np.testing.assert_array_equal(plain[()], data)
        np.testing.assert_array_equal(gz[()], data)


def test_other_pipelines_take_the_ordinary_write(tmp_path, pool):
    data = np.arange(300.0)
    with h5py.File(tmp_path / "b.h5", "w") as f:
        lzf = f.create_dataset("lzf", shape=(300,), dtype=np.float32, chunks=(100,), compression="lzf")
        plain = f.create_dataset("plain", shape=(300,), dtype=np.float64, chunks=(100,), fletcher32=True)
        two_d = f.create_dataset("two_d", shape=(3, 100), dtype=np.float64, chunks=(1, 100), compression="gzip")
        contiguous = f.create_dataset("contiguous", shape=(300,), dtype=np.float64)
        assert all(chunk_pipeline(d) is None for d in (lzf, plain, two_d, contiguous))
        write_1d(lzf, 0, data, pool)
        write_1d(plain, 50, data[50:], pool)
        write_1d(contiguous, 0, data, pool)
        np.testing.assert_array_equal(contiguous[()], data)
        np.testing.assert_array_equal(lzf[()], data)
        np.testing.assert_array_equal(plain[50:], data[50:])


@pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")  # 1e39 -> inf, on purpose
def test_float_casts_are_numpys_on_every_path(tmp_path, pool):
    """float64 -> float32 is numpy's IEEE cast whichever path a value takes (whole chunk, partial, plain).

    The value just above FLT_MAX that rounds to FLT_MAX is where HDF5's own conversion differs
    (it gives inf); the other edge values (ties, subnormals, overflow, inf, nan, -0) agree.
    """
    edge = np.array([3.4028235e38, 1 + 2.0 ** -24, 1 + 3 * 2.0 ** -24, 1e-40, 1e-46, 1e39, -np.inf, np.nan, -0.0])
    data = np.random.default_rng(2).normal(size=350)
    for at in (10, 150, 340):  # the first and last lie in partial chunks, the middle in a whole one
        data[at:at + edge.size] = edge
    want = data.astype(np.float32)
    assert want[10] == np.finfo(np.float32).max  # IEEE round to nearest, not inf
    with h5py.File(tmp_path / "c.h5", "w") as f:
        gz = f.create_dataset("gz", shape=(350,), dtype=np.float32, chunks=(100,), compression="gzip", shuffle=True)
        plain = f.create_dataset("plain", shape=(350,), dtype=np.float32, chunks=(100,))
        write_1d(gz, 5, data[5:], pool)
        write_1d(gz, 0, data[:5], pool)
        write_1d(plain, 0, data, pool)
        for ds in (gz, plain):
            assert ds[()].tobytes() == want.tobytes(), ds.name


def test_other_kinds_keep_hdf5s_conversion(tmp_path, pool):
    """int64 into int32 goes through HDF5 (which clips), not numpy's cast (which would wrap)."""
    data = np.array([2 ** 40, -2 ** 40, 7] * 100, dtype=np.int64)
    with h5py.File(tmp_path / "e.h5", "w") as f:
        ours = f.create_dataset("ours", shape=(300,), dtype=np.int32, chunks=(100,))
        hdf5 = f.create_dataset("hdf5", shape=(300,), dtype=np.int32, chunks=(100,))
        write_1d(ours, 0, data, pool)
        hdf5[:] = data
        np.testing.assert_array_equal(ours[()], hdf5[()])
        assert ours[0] != np.int64(2 ** 40).astype(np.int32)  # HDF5 did not wrap


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int64, np.int16])
@pytest.mark.parametrize("shuffle, level", [(True, 1), (False, 1), (True, 9)])
def test_direct_chunks_are_the_bytes_hdf5_writes(tmp_path, shuffle, level, dtype):
    # the module's claim: "the file is the one HDF5 would have written": a whole chunk stored directly holds
    # the same bytes as the chunk HDF5's own filter pipeline stores (zlib at the dataset's level, same zlib;
    # HDF5's own shuffle against the compiled one of 4- and 8-byte elements and numpy's copy of 2-byte ones)
    data = (1e3 * np.cumsum(np.random.default_rng(3).normal(size=400))).astype(dtype)
    filters = dict(compression="gzip", compression_opts=level, shuffle=shuffle)
    with ThreadPoolExecutor(2) as pool, h5py.File(tmp_path / "a.h5", "w") as f:
        ours = f.create_dataset("ours", shape=(400,), dtype=dtype, chunks=(100,), **filters)
        hdf5 = f.create_dataset("hdf5", shape=(400,), dtype=dtype, chunks=(100,), **filters)
        write_1d(ours, 0, data, pool)
        hdf5[:] = data
        for s in (0, 100, 200, 300):
            assert ours.id.read_direct_chunk((s,)) == hdf5.id.read_direct_chunk((s,)), s


def test_unaligned_writes_keep_every_sample(tmp_path):
    # partial chunks at both ends around whole ones: every sample once, nothing else touched (fill NaN)
    data = np.random.default_rng(4).normal(size=1000)
    with h5py.File(tmp_path / "c.h5", "w") as f:
        ds = f.create_dataset("x", shape=(1000,), dtype=np.float64, chunks=(100,), fillvalue=np.nan)
        write_1d(ds, 150, data[150:733])
        back = ds[()]
    np.testing.assert_array_equal(back[150:733], data[150:733])
    assert np.all(np.isnan(back[:150])) and np.all(np.isnan(back[733:]))


@pytest.mark.parametrize("shuffle", [True, False])
@pytest.mark.parametrize("isal_level", [0, 1, 2, 3])
def test_isal_chunks_hold_the_bytes_hdf5_compresses(tmp_path, pool, shuffle, isal_level):
    # the module's claim for isal_level: ISA-L's zlib streams of the very bytes HDF5's pipeline deflates,
    # read back through the dataset's own filter; the stored streams are ISA-L's, not zlib's
    from isal import isal_zlib

    data = np.cumsum(np.random.default_rng(5).normal(size=1000)).astype(np.float32)
    filters = dict(compression="gzip", compression_opts=1, shuffle=shuffle)
    with h5py.File(tmp_path / "a.h5", "w") as f:
        ours = f.create_dataset("ours", shape=(1000,), dtype=np.float32, chunks=(200,), **filters)
        hdf5 = f.create_dataset("hdf5", shape=(1000,), dtype=np.float32, chunks=(200,), **filters)
        write_1d(ours, 50, data[50:950], pool, isal_level=isal_level)  # chunks 200 ... 800 whole, two partial
        hdf5[50:950] = data[50:950]
        np.testing.assert_array_equal(ours[50:950], data[50:950])
        for s in (200, 400, 600):
            mask, stored = ours.id.read_direct_chunk((s,))
            _, theirs = hdf5.id.read_direct_chunk((s,))
            assert mask == 0 and zlib.decompress(stored) == zlib.decompress(theirs), s
            raw = data[s:s + 200]
            raw = np.ascontiguousarray(raw.view(np.uint8).reshape(-1, 4).T).tobytes() if shuffle else raw.tobytes()
            assert stored == isal_zlib.compress(raw, isal_level) and stored != zlib.compress(raw, 1), s
        # the partial chunks at the ends are HDF5's own
        assert ours.id.read_direct_chunk((0,)) == hdf5.id.read_direct_chunk((0,))
        assert ours.id.read_direct_chunk((800,)) == hdf5.id.read_direct_chunk((800,))


@pytest.mark.parametrize("bad", [-1, 4, 9])
def test_isal_level_out_of_range_is_refused(tmp_path, pool, bad):
    with h5py.File(tmp_path / "a.h5", "w") as f:
        ds = f.create_dataset("x", shape=(100,), dtype=np.float32, chunks=(50,), compression="gzip")
        with pytest.raises(ValueError, match="isal_level"):
            write_1d(ds, 0, np.ones(100), pool, isal_level=bad)
        assert np.all(ds[()] == 0.0)  # refused before anything was written (0 is the fill value)
