"""The static-map statements of paper Sec. res:static (simulator.statics), as the calibrated model meets them."""

from __future__ import annotations

import pytest

from simulator.calibration import CALIBRATION
from simulator.statics import STATEMENTS, Statement

NOT_MET = {
    "ms_slit_standoff_m": "the isotropic source cloud cannot confine the mass spectrometer's field to 0.25 cm (docs/physics.md)",
}


@pytest.mark.parametrize(
    "statement",
    [
        pytest.param(st, id=st.key, marks=pytest.mark.xfail(strict=True, reason=NOT_MET[st.key]))
        if st.key in NOT_MET
        else pytest.param(st, id=st.key)
        for st in STATEMENTS
    ],
)
def test_static_statement(statement: Statement) -> None:
    value = statement.evaluate(CALIBRATION)
    assert statement.holds(value), (statement.key, value, statement.target)
