"""The process that writes results.csv for :class:`orchestrator.outputs.results_csv.CsvWriter`.

Standard library only: it starts in a few tens of milliseconds (numpy's import alone takes
a tenth of a second) and formats the first rows as soon as they arrive, so the run does not
wait for it while the pipe fills. Messages on stdin: an 8-byte length, then the bytes; first
the header text, then blocks of rows x columns little-endian float64 (time first in each row),
or, for rows with columns that are not floats, a block of rows = -1 followed by CSV text to write as it is.
Run: python -c "from orchestrator.outputs.csv_pipe import main; main()" FILE
"""
import signal
import struct
import sys
from array import array


def csv_lines(values, rows: int, cols: int) -> str:
    """``rows`` x ``cols`` floats (a flat sequence, row by row) as CSV lines, each float in its
    shortest round-trip repr."""
    flat = values.tolist() if hasattr(values, "tolist") else list(values)
    return "".join(",".join(map(repr, flat[i:i + cols])) + "\n" for i in range(0, rows * cols, cols))


def main() -> None:
    """Write what arrives on stdin to the file named on the command line; it ignores Ctrl-C (that is for the
    run) and writes everything it was sent, also when the sender dies (a block cut short is dropped)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    source = sys.stdin.buffer

    def message():
        size = source.read(8)
        if len(size) < 8:
            return None
        return source.read(struct.unpack("<q", size)[0])

    with open(sys.argv[1], "w", newline="\n") as out:
        header = message()
        if header is None:
            return
        out.write(header.decode())
        while (data := message()) is not None:
            rows, cols = struct.unpack("<qq", data[:16])
            if rows == -1:                              # text the sender formatted (typed columns)
                out.write(data[16:].decode())
                out.flush()
                continue
            if len(data) != 16 + 8 * rows * cols:
                break                                   # the sender died in the middle of a block
            values = array("d")
            values.frombytes(data[16:])
            if sys.byteorder == "big":
                values.byteswap()
            out.write(csv_lines(values, rows, cols))
            out.flush()
