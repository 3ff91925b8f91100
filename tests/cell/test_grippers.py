"""Gripper rules: the overhang a fabric may take beyond a gripper follows its bending length."""

import pytest

from factories.cells import NCF
from pipeline.cell import grippers as rules
from pipeline.cell.model import AssignSpec, load_cell


@pytest.fixture(scope="module")
def library():
    return load_cell().library


def test_bending_length_is_peirces_from_rigidity_and_weight():
    # data/materials.json: CF-NCF-300, G = 2.682e-4 N·m from c = 45 mm
    ncf = NCF.model_copy(update={"bending_rigidity_Nm": 2.682e-4})
    assert rules.bending_length_mm(ncf) == pytest.approx(45.0, abs=0.05)
    # eight times the rigidity doubles the bending length
    stiff = ncf.model_copy(update={"bending_rigidity_Nm": 8 * 2.682e-4})
    assert rules.bending_length_mm(stiff) == pytest.approx(90.0, abs=0.1)


def test_overhang_along_is_two_bending_lengths_each_end(library):
    bar = library.get("SV-2400")
    spec = AssignSpec()
    c = rules.bending_length_mm(NCF)
    assert rules.size_fault(bar, 2400 + 2 * c * 2 - 2, None, NCF, spec) is None
    fault = rules.size_fault(bar, 2400 + 2 * c * 2 + 2, None, NCF, spec)
    assert fault.startswith("too large") and "bending length 45 mm" in fault


def test_a_stiffer_fabric_may_overhang_further(library):
    bar = library.get("SV-1800")
    spec = AssignSpec()
    ply_along = 2100.0  # 150 mm beyond each end of an 1800 mm bar
    assert rules.size_fault(bar, ply_along, None, NCF, spec)  # c = 45 mm: at most 90 mm
    stiff = NCF.model_copy(update={"bending_rigidity_Nm": 8 * NCF.bending_rigidity_Nm})  # c = 90 mm
    assert rules.size_fault(bar, ply_along, None, stiff, spec) is None


def test_the_cell_factor_scales_the_overhang_along_and_across(library):
    bar = library.get("SV-2400")
    c = rules.bending_length_mm(NCF)
    strict = AssignSpec(overhang_bending_lengths=1.0)
    assert rules.allowed_overhang_mm(NCF, strict) == pytest.approx(c)
    assert rules.size_fault(bar, 2400 + 1.5 * c, None, NCF, AssignSpec()) is None
    assert "along" in rules.size_fault(bar, 2400 + 2.5 * c, None, NCF, strict)
    # across a single bar: 120 mm + 2 × 2c
    assert rules.size_fault(bar, 1000, 120 + 4 * c - 2, NCF, AssignSpec()) is None
    assert "across" in rules.size_fault(bar, 1000, 120 + 4 * c + 2, NCF, AssignSpec())
