"""The rows of a table file, CSV or Parquet, as text cells (:func:`read_rows`): what ``[[inputs]]`` files and
``identify``'s logs are read from.

A Parquet file (``.parquet``, read with pyarrow, the ``parquet`` extra) gives the cells that results.csv
would hold for the same values, so that one reader checks both: floats in their shortest round-trip repr
(the same double back), integers exactly, Booleans 1/0, Strings as they are, Binary as hex.
"""
from __future__ import annotations

import csv
from pathlib import Path

from ..common.errors import ScenarioError


def read_rows(path, where: str) -> list:
    """[header, row, ...] of the file at ``path``, each a list of str; blank CSV lines are dropped. Raises
    ScenarioError naming ``where`` for a file that cannot be read (OSError, not UTF-8, not Parquet)."""
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        return _parquet_rows(path, where)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{where}: no such file") from None
    except (UnicodeDecodeError, OSError) as exc:
        raise ScenarioError(f"{where}: cannot be read as a CSV text file ({exc})") from None
    return [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]


def _cell(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    return "" if value is None else str(value)


def read_parquet(path, where: str):
    """The Parquet file at ``path`` as a pyarrow Table; ScenarioError naming ``where`` when pyarrow is missing
    (naming the extra), the file is not there, or it is not a readable Parquet file."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise ScenarioError(f"{where}: reading Parquet needs pyarrow, which is not installed: pip install "
                            f"'delta-cosim[parquet]'") from None
    if not Path(path).is_file():
        raise ScenarioError(f"{where}: no such file")
    try:
        return pq.read_table(path)
    except Exception as exc:      # pyarrow's ArrowInvalid and kin: not a Parquet file, or cut short
        raise ScenarioError(f"{where}: not a readable Parquet file ({' '.join(str(exc).split())})") from None


def _parquet_rows(path: Path, where: str) -> list:
    table = read_parquet(path, where)
    columns = [[_cell(v) for v in table.column(i).to_pylist()] for i in range(table.num_columns)]
    return [list(table.column_names)] + [list(row) for row in zip(*columns)]
