"""`fleet plan --layout ... --time-limit S`: the search stops at the given wall time with a clear
error that names the stations and the option, and a bad limit is refused by the parser."""

from __future__ import annotations

from pathlib import Path

import pytest

from fleet.cli import main

PAPER_SITE = Path(__file__).resolve().parents[2] / "layouts" / "paper-site.yaml"
WAREHOUSE = PAPER_SITE.with_name("warehouse.yaml")


def test_a_short_time_limit_stops_the_search_with_a_clear_error(tmp_path: Path, capsys) -> None:
    # The warehouse's lattice search from the dock into an aisle takes far more than 10 ms: the
    # wall-time safety net stops it in the path stage, before any solve.
    out = tmp_path / "route.json"
    args = ["plan", "--layout", str(WAREHOUSE), "--from", "dock-in", "--to", "A5-13"]
    code = main([*args, "--time-limit", "0.01", "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "no route from dock-in to A5-13" in err
    assert "search limit" in err or "time limit" in err
    assert "--time-limit" in err
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("value", ["0", "-3", "nan", "soon"])
def test_a_bad_time_limit_is_refused(value: str, tmp_path: Path, capsys) -> None:
    args = ["plan", "--layout", str(PAPER_SITE), "--from", "ex1-start", "--to", "ex3-start"]
    with pytest.raises(SystemExit) as exc:
        main([*args, "--time-limit", value, "--json", str(tmp_path / "r.json")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--time-limit" in err and "time limit" in err
