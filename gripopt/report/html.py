"""The run report: one self-contained HTML page (docs/decisions.md, ``report.html``).

The page carries everything inline — CSS in a ``<style>`` element, figures as base64
``data:image/png`` URIs, no scripts, no links to fetch — so it can be mailed, archived
or opened offline and still show everything. Every piece of text from the report dict
is HTML-escaped: part names, notes and file names come from users.
"""

from __future__ import annotations

import base64
import difflib
import html
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from gripopt.common.files import write_bytes_atomic

#: The keys :func:`render_report` reads, in the order their sections appear.
REPORT_KEYS = (
    "title",
    "summary",
    "best",
    "indices",
    "images",
    "tables",
    "history",
    "history_columns",
    "files",
    "reproduce",
    "notes",
)

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; color: #222;
       max-width: 64rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45; }
h1 { font-size: 1.6rem; border-bottom: 2px solid #222; padding-bottom: .3rem; }
h2 { font-size: 1.2rem; margin-top: 2rem; }
table { border-collapse: collapse; margin: .5rem 0; font-size: .92rem; }
th, td { border: 1px solid #ccc; padding: .25rem .6rem; text-align: left; }
th { background: #f2f2f2; }
td.number { text-align: right; font-variant-numeric: tabular-nums; }
.scroll { max-height: 28rem; overflow: auto; border: 1px solid #ddd; }
.scroll table { margin: 0; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #555; }
pre { background: #f6f6f6; padding: .7rem; overflow-x: auto; border: 1px solid #ddd; }
"""


def _text(value: Any) -> str:
    """A cell value as escaped text: floats to 6 significant digits, None/NaN as '—'."""
    if value is None:
        return "—"
    if isinstance(value, float):
        return "—" if math.isnan(value) else html.escape(f"{value:.6g}")
    if isinstance(value, (tuple, list)) and len(value) == 2:
        # a (low, high) interval
        return f"[{_text(value[0])}, {_text(value[1])}]"
    return html.escape(str(value))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _cell(tag: str, value: Any) -> str:
    css = ' class="number"' if tag == "td" and _is_number(value) else ""
    return f"<{tag}{css}>{_text(value)}</{tag}>"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], scroll: bool = False) -> str:
    """An HTML table; short rows are padded so every row has a cell per column."""
    width = max([len(header), *(len(row) for row in rows)])
    header = list(header) + [""] * (width - len(header))
    lines = ["<table>", "<thead><tr>" + "".join(_cell("th", h) for h in header) + "</tr></thead>"]
    lines.append("<tbody>")
    for row in rows:
        cells = list(row) + [""] * (width - len(row))
        lines.append("<tr>" + "".join(_cell("td", value) for value in cells) + "</tr>")
    lines.append("</tbody></table>")
    table = "\n".join(lines)
    return f'<div class="scroll">{table}</div>' if scroll else table


def _image(caption: str, png: bytes) -> str:
    if not isinstance(png, (bytes, bytearray)):
        raise TypeError(
            f"The image '{caption}' of the report must be PNG bytes. "
            f"Got {type(png).__name__} instead."
        )
    encoded = base64.b64encode(bytes(png)).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{encoded}" alt="{_text(caption)}">'
        f"<figcaption>{_text(caption)}</figcaption></figure>"
    )


def _check_keys(report: Mapping[str, Any]) -> None:
    unknown = [key for key in report if key not in REPORT_KEYS]
    if unknown:
        key = unknown[0]
        close = difflib.get_close_matches(str(key), REPORT_KEYS, n=1)
        hint = f" — did you mean '{close[0]}'?" if close else ""
        raise ValueError(
            f"unknown key '{key}' in the report{hint} Accepted: {', '.join(REPORT_KEYS)}."
        )
    if not report.get("title"):
        raise ValueError("The 'title' of the report must be a non-empty string. Got none instead.")


def render_report(report: Mapping[str, Any]) -> str:
    """Render a run report as one self-contained HTML page.

    Sections appear in a fixed order and only when their key is given.

    Parameters
    ----------
    report : dict
        ``title`` : str, required.
        ``summary`` : list of (label, value) — task, part, gripper, family, method,
        seed, trials per evaluation, number of evaluations, wall time.
        ``best`` : list of (variable, value with unit) — the chosen design.
        ``indices`` : list of (index, value, weight, 95 % interval) — the interval may
        be a ``(low, high)`` pair or text.
        ``images`` : list of (caption, PNG bytes) — embedded as ``data:`` URIs.
        ``tables`` : list of (heading, columns, rows) — further tables (baselines,
        agreement figures), each row a sequence of cells.
        ``history`` : list of dict — one row per evaluation.
        ``history_columns`` : list of str — the history columns, in order; default the
        keys of the rows in first-seen order.
        ``files`` : list of (file name, description) — the run's output files.
        ``reproduce`` : str — a shell command, shown verbatim.
        ``notes`` : list of str — paragraphs.

    Returns
    -------
    str
        The HTML document.

    Raises
    ------
    ValueError
        If ``title`` is missing or a key is unknown (with the closest accepted key).
    """
    _check_keys(report)
    title = _text(report["title"])
    body = [f"<h1>{title}</h1>"]

    if report.get("summary"):
        rows = "\n".join(
            f"<tr><th>{_text(label)}</th>{_cell('td', value)}</tr>"
            for label, value in report["summary"]
        )
        body.append(f'<h2>Summary</h2>\n<table class="summary">\n{rows}\n</table>')
    if report.get("best"):
        body.append("<h2>Chosen design</h2>\n" + _table(("Variable", "Value"), report["best"]))
    if report.get("indices"):
        header = ("Index", "Value", "Weight", "95% interval")
        body.append("<h2>Quality indices</h2>\n" + _table(header, report["indices"]))
    if report.get("images"):
        figures = "\n".join(_image(caption, png) for caption, png in report["images"])
        body.append(f"<h2>Figures</h2>\n{figures}")
    for heading, columns, rows in report.get("tables") or ():
        body.append(f"<h2>{_text(heading)}</h2>\n" + _table(columns, rows, scroll=len(rows) > 20))
    if report.get("history"):
        history = report["history"]
        columns = report.get("history_columns") or list(
            dict.fromkeys(key for row in history for key in row)
        )
        rows = [[row.get(column) for column in columns] for row in history]
        body.append(
            f"<h2>History ({len(history)} evaluations)</h2>\n"
            + _table(columns, rows, scroll=len(rows) > 20)
        )
    if report.get("files"):
        body.append("<h2>Files</h2>\n" + _table(("File", "Description"), report["files"]))
    if report.get("reproduce"):
        body.append(
            f"<h2>Reproduce</h2>\n<pre><code>{html.escape(report['reproduce'])}</code></pre>"
        )
    if report.get("notes"):
        paragraphs = "\n".join(f"<p>{_text(note)}</p>" for note in report["notes"])
        body.append(f"<h2>Notes</h2>\n{paragraphs}")

    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{title}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


def write_report(report: Mapping[str, Any], path: str | os.PathLike) -> None:
    """Render the report (see :func:`render_report`) and write it atomically as UTF-8.

    Parameters
    ----------
    report : dict
    path : path-like
        Usually ``results/<task>/<run-id>/report.html``.
    """
    write_bytes_atomic(path, render_report(report).encode("utf-8"))
