"""results.csv's floats formatted in C (orchestrator.outputs.csv_format, Ryu's digits) are byte for byte what
``repr`` writes: checked on doubles of every kind against Python's own repr, an independent formatter."""
import errno
import os

import numpy as np
import pytest

from orchestrator.outputs import csv_format, csv_pipe, row_pipe


@pytest.fixture(scope="module")
def formatter(tmp_path_factory):
    target = csv_format.library_path(tmp_path_factory.mktemp("cache"))
    build = csv_format.start_build(target)
    assert build is not None, "no C compiler: the formatter cannot be built"
    made = csv_format.finish_build(build)
    assert made is not None and target.is_file()
    return made


def _doubles(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2**64, n, dtype=np.uint64)              # any bit pattern: subnormals, huge, tiny
    scaled = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    decimals = rng.integers(0, 12, n)
    short = np.round(rng.standard_normal(n) * 10.0 ** decimals) / 10.0 ** decimals   # few digits: 0.25, 1.5
    edges = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1e16, 1e15, 9999999999999998.0, 1e17, 1e-4, 1e-5,
                      9.999e-5, 0.0001, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 0.5, 1.0,
                      2.0**53, 2.0**53 + 2, 2.0**63, 1e22, 1e23, 123456789012345680.0, 1e100, 1e-100, -1e-7])
    whole = rng.integers(-10**17, 10**17, n).astype(float)
    return np.concatenate([bits.view(np.float64), scaled, short, edges, whole, -whole])


def test_every_double_is_written_as_repr_writes_it(formatter):
    values = _doubles(200_000)
    text = bytes(formatter.lines(values.astype("<f8").tobytes(), len(values), 1)).decode()
    assert text == "".join(repr(v) + "\n" for v in values.tolist())


def test_rows_are_laid_out_as_the_python_writer_lays_them_out(formatter):
    rows = _doubles(3000, seed=1)[:9000].reshape(-1, 9)
    text = bytes(formatter.lines(rows.astype("<f8").tobytes(), *rows.shape)).decode()
    assert text == csv_format.repr_lines(rows.ravel(), *rows.shape)


def test_the_writer_formats_with_repr_until_the_library_is_built_and_the_bytes_are_the_same(tmp_path, monkeypatch):
    """A first run on a machine: the sink starts the compiler and writes with repr meanwhile; the file is the
    same as one written with the library from the first block."""
    monkeypatch.setattr(csv_format, "library_path", lambda cache: tmp_path / "cache" / "f.so")
    rows = _doubles(600, seed=2).reshape(-1, 4)
    files = []
    for name in ("first.csv", "second.csv"):
        sink = csv_pipe.CsvSink(tmp_path / name, b"time,a,b,c\n", str(tmp_path / "cache"))
        used_library = sink._format is not None
        for block in np.array_split(rows, 10):
            sink.block(len(block), 4, float(block[-1, 0]), memoryview(block.astype("<f8").tobytes()))
        sink.close()
        files.append(((tmp_path / name).read_bytes(), used_library))
    (first, library_then), (second, library_now) = files
    assert not library_then and library_now      # built during the first file, used from the start of the second
    assert first == second == b"time,a,b,c\n" + csv_format.repr_lines(rows.ravel(), *rows.shape).encode()


def test_a_write_that_fails_leaves_the_file_whole_up_to_its_last_block(tmp_path):
    """A size limit in the middle of a block: the file is cut back to the blocks before it, and the answer
    names the OS error and the time of the last row in the file."""
    import resource
    import subprocess
    import sys

    rows = np.column_stack([np.arange(4000) * 1e-3, np.sin(np.arange(4000.0))])
    limit = 40_000
    payload = row_pipe.frame(b"time,y\n")
    for block in np.array_split(rows, 40):
        payload += row_pipe.frame(row_pipe.BLOCK.pack(len(block), 2, float(block[-1, 0])) + block.astype("<f8").tobytes())

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    out = tmp_path / "r.csv"
    done = subprocess.run([sys.executable, "-c", "from orchestrator.outputs.csv_pipe import main; main()",
                           str(tmp_path / "cache"), str(out)], input=payload, capture_output=True,
                          preexec_fn=limited, timeout=120)
    assert done.returncode == 1, done.stderr.decode()[-2000:]
    status, reason, last = done.stdout.decode().strip().split("\t")
    assert status == "error" and reason == os.strerror(errno.EFBIG)
    lines = out.read_text().splitlines()
    assert 0 < out.stat().st_size <= limit and lines[0] == "time,y"
    assert [float(x.split(",")[0]) for x in lines[1:]] == rows[:len(lines) - 1, 0].tolist()   # whole rows, in order
    assert float(last) == float(lines[-1].split(",")[0])
    assert len(lines) - 1 in [sum(len(b) for b in np.array_split(rows, 40)[:k]) for k in range(41)]   # whole blocks
