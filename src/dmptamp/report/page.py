"""The report page's own style sheet and script, and the safe embedding of its data.

The page is one HTML file that opens from disk: no server, no external resources, no library;
its figures and video are embedded as ``data:`` URIs (:func:`data_uri`).
The style sheet and the script are package data (``dmptamp/report/assets``), read with
:mod:`importlib.resources` and embedded in the page. The script is plain JavaScript (about
35 kB) in parts, one file per part of the page, joined in :data:`SCRIPT_PARTS`'s order into the
body of one function (they share its scope; nothing leaks into the page's globals). It reads the
run's data from a ``<script type="application/json">`` block (the ``results.json`` /
``compare.json`` dicts as written, see :func:`json_script`) and

* (``tables.js``) makes every ``table.interactive`` sortable (click a header; again to reverse;
  rows without a value stay last) and filterable (free text over the row and its plan, and a
  status menu);
* (``tasks.js``) expands a task row into its details: message and notes, the start and goal
  grids, times, counters, the plan, and per action the stage timings and every attempt with its
  pick, place and re-routed place (kind, status, inputs (r_c, r_L), message, path metrics when
  present, every shape tried with its inputs, status, failing step and colliding bodies); fields
  the script does not know are rendered generically (``helpers.js``), named by their key and
  with the unit their key's suffix gives (``_s`` seconds, ``_m`` metres), so records that gain
  fields still render;
* (``faults.js``) for a task of a run with injected faults, lists each fault in time order with
  what it did, whether and by which executive event it was detected, the executive's events
  that followed it, and whether the task recovered;
* (``explore.js``) draws each experiment's (r_c, r_L) inputs and its online compute against
  plan length as clickable SVG scatters: a point lists the movements or the task behind it, and
  a link opens that task's row expanded (``#run0-task3``).

Without JavaScript the page still shows the summary tables, the fault summaries, the figures and
the static task tables that :mod:`dmptamp.report.html` writes.
"""

from __future__ import annotations

import base64
import functools
import json
import math
from collections.abc import Mapping
from importlib.resources import files
from pathlib import Path
from typing import Any

#: Element id of the embedded data block.
DATA_ID = "dmptamp-data"

#: The script's parts (files in ``dmptamp/report/assets``), in the order they are joined.
SCRIPT_PARTS = ("helpers.js", "tables.js", "tasks.js", "faults.js", "explore.js", "start.js")

# JSON inside <script>: escape what could end the element or open a comment (<, >, &) and the
# two line separators that older JavaScript parsers reject; the value is unchanged for JSON.parse.
_ESCAPES = {
    "<": "\\u003c",
    ">": "\\u003e",
    "&": "\\u0026",
    "\u2028": "\\u2028",
    "\u2029": "\\u2029",
}


def _plain(value: Any) -> Any:
    """JSON-safe copy: non-finite floats become None (JSON has no NaN), tuples become lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return _plain(value.tolist())
    return value


def json_script(data: Any, element_id: str = DATA_ID) -> str:
    """``data`` as a ``<script type="application/json">`` element that cannot break the page.

    The same escaping as Django's ``json_script``: ``<``, ``>`` and ``&`` become ``\\u003c``,
    ``\\u003e`` and ``\\u0026``, so a string holding ``</script>`` or ``<!--`` stays inside the
    element; non-finite floats become ``null``.

    Args:
        data: Plain data (dicts, lists, strings, numbers, numpy values).
        element_id: The element's id.

    Returns:
        The element's HTML.
    """
    text = json.dumps(_plain(data), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    for char, escaped in _ESCAPES.items():
        text = text.replace(char, escaped)
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _asset(name: str) -> str:
    return files("dmptamp.report").joinpath("assets", name).read_text(encoding="utf-8")


@functools.cache
def page_css() -> str:
    """The page's style sheet (``assets/page.css``)."""
    return _asset("page.css")


@functools.cache
def page_script() -> str:
    """The page's script: :data:`SCRIPT_PARTS` joined inside one strict-mode function."""
    body = "\n".join(_asset(name) for name in SCRIPT_PARTS)
    return '\n(function () {\n"use strict";\n' + body + "})();\n"


def data_uri(path: str | Path, mime: str) -> str:
    """The file at ``path`` as a base64 ``data:`` URI of type ``mime``, to embed in the page (an
    image's or a video's ``src``), so that the HTML file alone shows everything."""
    return f"data:{mime};base64,{base64.b64encode(Path(path).read_bytes()).decode('ascii')}"
