"""``.. splitbottom-case-schema::``: the reference of the DEM case file, from the code.

After the reshape the case models provide ``dem_cases.case.schema.reference_rst()`` (sections
with list-tables, generated from the pydantic models): its output is used as it is.  Before it
(the hand-written schema engine) the tables are generated here from ``dem_cases.case.SCHEMA``,
a ``{section: {field: Field}}`` dict.  Either way the page is never written by hand.
"""

from __future__ import annotations

import importlib

from _rstgen import GeneratedRST, escape, list_table, literal

TITLES = {"": "Top level"}


def _reference_function():
    try:
        module = importlib.import_module("dem_cases.case.schema")
    except ImportError:
        return None
    fn = getattr(module, "reference_rst", None)
    return fn if callable(fn) else None


def _default(f) -> str:
    if f.default is None:  # required, or derived from other fields (see the meaning)
        return "—"
    if isinstance(f.default, bool):
        return literal(str(f.default).lower())
    if isinstance(f.default, str):
        return literal(repr(f.default).replace("'", '"'))
    return literal(f.default)


def schema_lines(schema) -> list[str]:
    """Sections and list-tables of a ``{section: {field: Field}}`` schema."""
    out: list[str] = []
    for section, fields in schema.items():
        title = TITLES.get(section, f"[{section}]")
        out += [escape(title), "-" * len(escape(title)), ""]
        rows = []
        for key, f in fields.items():
            applies = f"{f.only[0]} = {f.only[1]}" if f.only else ""
            rows.append([
                literal(key),
                literal(f.expected()),
                _default(f),
                literal(applies),
                escape(f.doc),
            ])
        out += list_table(["field", "allowed", "default", "only when", "meaning"], rows,
                          widths=[16, 30, 12, 14, 40])
    return out


def reference_lines() -> list[str]:
    fn = _reference_function()
    if fn is not None:
        return fn().splitlines()
    case = importlib.import_module("dem_cases.case")
    schema = getattr(case, "SCHEMA", None)
    if schema is None:
        raise ImportError("neither dem_cases.case.schema.reference_rst() nor "
                          "dem_cases.case.SCHEMA exists: the case schema page has no source")
    return schema_lines(schema)


class CaseSchema(GeneratedRST):
    def lines(self) -> list[str]:
        return reference_lines()


def setup(app):
    app.add_directive("splitbottom-case-schema", CaseSchema)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
