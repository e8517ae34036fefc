"""``.. splitbottom-case-schema::``: the reference of the DEM case file, from the code.

The tables come from ``dem_cases.case.schema.reference_rst()``, which generates them from the
pydantic models of the case sections (field, type, default, allowed values, unit, meaning):
the page is never written by hand.
"""

from __future__ import annotations

from _rstgen import GeneratedRST


class CaseSchema(GeneratedRST):
    def lines(self) -> list[str]:
        from dem_cases.case.schema import reference_rst

        return reference_rst().splitlines()


def setup(app):
    app.add_directive("splitbottom-case-schema", CaseSchema)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
