"""scripts/firmware_table.py: the firmware's budgets, read from
crates/hafc-firmware/budgets.toml, and their enforcement."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def table():
    spec = importlib.util.spec_from_file_location("firmware_table",
                                                  ROOT / "scripts" / "firmware_table.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_budgets_come_from_the_file_and_a_figure_over_its_limit_fails(
        capsys: pytest.CaptureFixture[str]) -> None:
    ft = table()
    assert ft.BUDGETS_FILE == ROOT / "crates" / "hafc-firmware" / "budgets.toml"
    names = [name for name, _, _ in ft.BUDGETS]
    assert "flash: hafc (Hybrid-only build), bytes" in names and len(names) == 7
    assert names[-2].startswith("the bus per SYNC") and names[-1].startswith("flash: a drive on a bus")
    assert all(target <= limit for _, target, limit in ft.BUDGETS)
    at_limit = {name: limit for name, _, limit in ft.BUDGETS}
    assert ft.budgets(at_limit) is True
    for name in names:
        over = dict(at_limit)
        over[name] += 1
        assert ft.budgets(over) is False, name
    assert "**over the limit**" in capsys.readouterr().out
