"""The results file: atomic appends, no duplicates, repair of a partial last line."""

from __future__ import annotations

import pytest

from experiments import ResultStore
from experiments.store import sort_rows


def row(key: str, trial: int = 0, method: str = "gut", value: float = 1.5) -> dict[str, object]:
    return {
        "episode_key": key,
        "trial": trial,
        "n_pursuers": 3,
        "speed_ratio": 1.05,
        "method": method,
        "value": value,
        "note": "",
    }


def test_rows_round_trip_exactly(tmp_path):
    path = tmp_path / "sub" / "results.csv"
    with ResultStore(path) as store:
        store.append(row("a", value=0.1 + 0.2))
        store.append(row("b", value=1e-300))
    again = ResultStore(path)
    assert len(again) == 2 and again.keys == {"a", "b"}
    assert [float(r["value"]) for r in again.rows()] == [0.1 + 0.2, 1e-300]  # repr round trip
    assert path.read_text().count("\n") == 3  # header + 2 rows, each newline-terminated


def test_duplicates_are_refused_before_and_after_reopening(tmp_path):
    path = tmp_path / "results.csv"
    with ResultStore(path) as store:
        store.append(row("a"))
        with pytest.raises(ValueError, match="already in"):
            store.append(row("a"))
    with pytest.raises(ValueError, match="already in"):
        ResultStore(path).append(row("a"))
    assert len(ResultStore(path)) == 1


def test_partial_trailing_line_is_cut_by_a_writer_and_ignored_by_a_reader(tmp_path):
    path = tmp_path / "results.csv"
    with ResultStore(path) as store:
        store.append(row("a"))
        store.append(row("b"))
    intact = path.read_bytes()
    path.write_bytes(intact + b"c,0,3,1.05,gu")  # a kill in the middle of a row
    reader = ResultStore(path, writable=False)
    assert reader.keys == {"a", "b"} and reader.discarded_bytes == 13
    assert path.read_bytes().endswith(b"gu")  # a reader never modifies the file
    writer = ResultStore(path)
    assert writer.discarded_bytes == 13 and path.read_bytes() == intact
    writer.append(row("c"))
    writer.close()
    assert ResultStore(path).keys == {"a", "b", "c"}


def test_partial_header_starts_afresh(tmp_path):
    path = tmp_path / "results.csv"
    path.write_bytes(b"episode_key,tri")
    store = ResultStore(path)
    assert len(store) == 0 and not path.exists()
    store.append(row("a"))
    store.close()
    assert ResultStore(path).keys == {"a"}


def test_damage_other_than_a_partial_last_line_raises(tmp_path):
    path = tmp_path / "results.csv"
    with ResultStore(path) as store:
        store.append(row("a"))
    with open(path, "a") as handle:
        handle.write("b,1\n")
    with pytest.raises(ValueError, match=r"results.csv:3: expected 7 fields, got 2"):
        ResultStore(path)
    other = tmp_path / "other.csv"
    other.write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="no 'episode_key' column"):
        ResultStore(other)


def test_rows_with_other_columns_or_line_breaks_are_refused(tmp_path):
    store = ResultStore(tmp_path / "results.csv")
    store.append(row("a"))
    extra = row("b") | {"more": 1}
    with pytest.raises(ValueError, match=r"extra \['more'\]"):
        store.append(extra)
    with pytest.raises(ValueError, match="line breaks"):
        store.append(row("c") | {"note": "two\nlines"})
    with pytest.raises(ValueError, match="read-only"):
        ResultStore(tmp_path / "results.csv", writable=False).append(row("d"))
    store.close()


def test_sort_rows_is_grid_order():
    rows = [
        {"n_pursuers": "5", "speed_ratio": "0.8", "method": "cb", "trial": "0", "episode_key": "e"},
        {
            "n_pursuers": "3",
            "speed_ratio": "1.5",
            "method": "gut",
            "trial": "1",
            "episode_key": "d",
        },
        {
            "n_pursuers": "3",
            "speed_ratio": "1.5",
            "method": "gut",
            "trial": "0",
            "episode_key": "c",
        },
        {"n_pursuers": "3", "speed_ratio": "1.5", "method": "pp", "trial": "0", "episode_key": "b"},
        {
            "n_pursuers": "3",
            "speed_ratio": "1.05",
            "method": "gut",
            "trial": "0",
            "episode_key": "a",
        },
    ]
    assert [r["episode_key"] for r in sort_rows(rows)] == ["a", "b", "c", "d", "e"]
