"""Results that print as the command line's tables, render in notebooks and
convert to pandas, while staying the dicts of numbers they are."""

from __future__ import annotations

import html
from typing import Any, Dict, List, Optional, Tuple, Union
from os import PathLike

from . import _hafc
from .result import Result, as_result


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas needs pandas: pip install pandas") from e
    return pd


def _html(columns: List[str], rows: List[Tuple[str, List[Any]]]) -> str:
    def cell(x: Any) -> str:
        return f"{x:.4g}" if isinstance(x, float) else html.escape(str(x))

    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        f"<tr><th>{html.escape(name)}</th>" + "".join(f"<td>{cell(x)}</td>" for x in xs) + "</tr>"
        for name, xs in rows
    )
    return f"<table><thead><tr><th></th>{head}</tr></thead><tbody>{body}</tbody></table>"


class SchemeTable(Result):
    """Table 2 of a reproduction: per scheme, the last execution's norms and
    their improvement over No-Comp in %. ``str()`` is the command line's
    table; the numbers are the dict's."""

    def __init__(self, rows: Dict[str, Dict[str, float]], text: str) -> None:
        super().__init__(rows)
        self._text = text

    def __str__(self) -> str:
        return self._text

    def _repr_html_(self) -> str:
        columns = sorted({k for row in self.values() for k in row},
                         key=lambda k: (k.endswith("percent"), k))
        return _html(columns, [(s, [row.get(c, "") for c in columns])
                               for s, row in self.items()])

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame``, one row per scheme (needs pandas)."""
        return _pandas().DataFrame.from_dict(dict(self), orient="index")


class StressResult(Result):
    """``hafc stress``'s result (``stress.json``'s content: ``cases``, each
    case's cell per scheme, ``executions``, ``event_execution``). ``str()``
    is the command line's table."""

    def __init__(self, result: Dict[str, Any], text: str) -> None:
        super().__init__(as_result(result))
        self._text = text

    def __str__(self) -> str:
        return self._text

    def _rows(self) -> List[Tuple[str, Dict[str, Any]]]:
        return [(f"{case} / {scheme}", cell)
                for case, schemes in self["cases"].items()
                for scheme, cell in schemes.items()]

    def _repr_html_(self) -> str:
        rows = self._rows()
        columns = list(rows[0][1]) if rows else []
        return _html(columns, [(name, [c[k] for k in columns]) for name, c in rows])

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame``, one row per case and scheme (needs pandas)."""
        pd = _pandas()
        records = [dict(case=case, scheme=scheme, **cell)
                   for case, schemes in self["cases"].items()
                   for scheme, cell in schemes.items()]
        return pd.DataFrame.from_records(records).set_index(["case", "scheme"])


def reproduce(testbed: Optional[_hafc.Testbed] = None, executions: int = 40, seed: int = 1,
              out: Optional[Union[str, PathLike[str]]] = None) -> Result:
    """The seven schemes, as ``hafc reproduce`` runs them: the summary as a
    dict, its ``table`` a :class:`SchemeTable` (``print`` shows the command
    line's table). With ``out``, also writes the logs and figures there.
    Releases the GIL while it runs."""
    summary, text = _hafc.reproduce(testbed, executions, seed, out)
    result: Result = as_result(summary)
    result["table"] = SchemeTable(summary["table"], text)
    return result


def stress(testbed: Optional[_hafc.Testbed] = None, executions: int = 40, seed: int = 1,
           out: Optional[Union[str, PathLike[str]]] = None) -> StressResult:
    """Every scheme through the built-in plant changes and sensor faults, as
    ``hafc stress`` runs them (at least 6 executions); with ``out``, writes
    ``stress.json`` and the figures there. Releases the GIL while it runs."""
    result, text = _hafc.stress(testbed, executions, seed, out)
    return StressResult(result, text)
