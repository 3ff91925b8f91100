"""Dependency, closure and Hasse matrices: properties, the artifact's validators, the drawing."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from pipeline.artifacts import DependenciesArtifact, Producer, transitive_closure
from pipeline.ordering import placement_order


@st.composite
def overlap_matrices(draw):
    n = draw(st.integers(1, 14))
    bits = draw(st.lists(st.booleans(), min_size=n * n, max_size=n * n))
    upper = np.triu(np.asarray(bits, dtype=bool).reshape(n, n), k=1)
    return upper | upper.T


@settings(max_examples=150, deadline=None)
@given(overlap_matrices())
def test_order_properties(overlap):
    order = placement_order(overlap)
    direct, closure, hasse = order.direct, order.closure, order.hasse
    n = len(overlap)
    # direct: exactly the overlaps, pointing up the stack
    assert np.array_equal(direct | direct.T, overlap.astype(int))
    assert not np.tril(direct).any()
    # closure: transitive, contains direct, acyclic
    assert ((closure @ closure > 0) <= (closure > 0)).all()
    assert (closure >= direct).all() and np.trace(closure) == 0
    assert np.array_equal(closure, transitive_closure(direct))
    # hasse: a subset of direct with the same closure, and no edge implied by a longer path
    assert (hasse <= direct).all()
    assert np.array_equal(transitive_closure(hasse), closure)
    assert not ((hasse @ closure > 0) & (hasse > 0)).any()
    DependenciesArtifact(producer=Producer(stage="parse"), inputs=[], plies=[f"P{i}" for i in range(n)],
                         direct=direct.tolist(), closure=closure.tolist(), hasse=hasse.tolist())


def _artifact(direct, closure, hasse):
    return DependenciesArtifact(producer=Producer(stage="parse"), inputs=[], plies=["a", "b", "c"],
                                direct=direct, closure=closure, hasse=hasse)


def test_validator_rejects_a_cycle():
    cycle = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    full = [[1, 1, 1], [1, 1, 1], [1, 1, 1]]
    with pytest.raises(ValidationError, match="cycle"):
        _artifact(cycle, full, cycle)


def test_validator_rejects_a_non_reduced_hasse():
    chain = [[0, 1, 1], [0, 0, 1], [0, 0, 0]]
    with pytest.raises(ValidationError, match="transitive reduction|longer path"):
        _artifact(chain, chain, chain)          # a→c is implied by a→b→c
    reduced = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
    _artifact(chain, chain, reduced)


def test_validator_rejects_a_wrong_closure():
    chain = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
    with pytest.raises(ValidationError, match="closure"):
        _artifact(chain, chain, chain)
