"""mkdocs hook: units in square brackets are not cross-references.

The docstrings give units in brackets, as in "t_end [s]" or "over [0, t_end] [s]". Python-Markdown
reads `[text] [s]` as a reference link, and mkdocs-autorefs then warns that it cannot find the
target `s`, which fails `mkdocs build --strict`. This filter drops exactly those warnings, where the
missing target is a unit (s, m, rad/s, N m^2, kg, Hz, -, ...). Any other missing target still warns.
"""

from __future__ import annotations

import logging
import re

_UNIT = r"(?:s|ms|us|m|mm|rad|mrad|urad|Hz|N|kg|Pa|GPa|J|W|deg|1)(?:\^-?\d)?"
_UNITS = re.compile(rf"^(?:-|{_UNIT}(?:[ /*]{_UNIT})*)$")
_MISSING = re.compile(r"Could not find cross-reference target '([^']*)'")


class _UnitReferences(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        match = _MISSING.search(record.getMessage())
        return not (match and _UNITS.match(match.group(1)))


def on_config(config, **kwargs):
    logging.getLogger("mkdocs.plugins.mkdocs_autorefs._internal.plugin").addFilter(_UnitReferences())
    return config
