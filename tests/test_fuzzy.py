import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payloadctl import GaussianBasis


def _direct(basis, x):
    grids = []
    for comp, cc, ww in zip(basis.components, basis.centres, basis.widths, strict=True):
        c, w = np.asarray(cc), np.asarray(ww)
        grids.append(np.exp(-0.5 * ((x[comp] - c) / w) ** 2))
    mu = grids[0]
    for g in grids[1:]:
        mu = (g[:, None] * mu[None, :]).reshape(-1)  # first component fastest
    return mu / mu.sum() if basis.normalised else mu


def test_paper_basis_layout():
    b = GaussianBasis.paper()
    assert b.size == 11
    np.testing.assert_allclose(b.centres[0], np.arange(11) * math.pi / 10, atol=1e-15)
    np.testing.assert_allclose(b.widths[0], math.pi / 10)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-3.0, 6.5), normalised=st.booleans())
def test_recurrence_equals_direct_formula(x, normalised):
    b = GaussianBasis.paper(normalised=normalised)
    np.testing.assert_allclose(b([x, 0.0]), _direct(b, np.array([x, 0.0])), rtol=1e-12, atol=1e-300)


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-50.0, 50.0))
def test_normalised_basis_sums_to_one(x):
    phi = GaussianBasis.paper()([x, 0.0])
    assert phi.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(phi >= 0)


@settings(max_examples=50, deadline=None)
@given(x1=st.floats(-1, 4), x2=st.floats(-3, 3), normalised=st.booleans())
def test_uneven_and_two_component_basis_match_direct(x1, x2, normalised):
    b = GaussianBasis(
        centres=[(0.0, 0.5, 2.0, 3.0), (-1.0, 0.0, 1.0)],
        widths=[(0.4, 0.5, 0.6, 0.7), 0.8],
        components=(0, 1),
        normalised=normalised,
    )
    assert b.size == 12
    x = np.array([x1, x2])
    np.testing.assert_allclose(b(x), _direct(b, x), rtol=1e-12, atol=1e-300)


def test_basis_without_memberships_is_rejected():
    with pytest.raises(ValueError, match="centres"):
        GaussianBasis(centres=(), widths=0.1)
    with pytest.raises(ValueError, match="count"):
        GaussianBasis.evenly_spaced(0, 1, 0)
    with pytest.raises(ValueError, match="widths"):
        GaussianBasis(centres=(0.0, 1.0), widths=-1.0)


@pytest.mark.parametrize("normalised", [True, False])
@pytest.mark.parametrize("x1", [-40.0, -0.5, 0.0, 0.7, 1.6, np.pi, 3.5, 6.0, 40.0])
def test_the_two_exponential_recurrence_gives_the_memberships_of_one_exponential_each(x1, normalised):
    """The kernel's memberships of an evenly spaced basis follow from two exponentials and a recurrence; states so
    far from the centres that it would leave the range of doubles (|x1| = 40, 6 rad) take one exp each."""
    from payloadctl.fuzzy import basis_lanes

    b = GaussianBasis.paper(normalised=normalised)
    R = b.size
    work = np.full(2 * R, np.nan)
    basis_lanes(b.parameters(), np.array([x1, 0.0]), 1, work, R, work, 0, np.zeros(4))
    activations = work[:R]
    phi = activations / activations.sum() if normalised else activations
    np.testing.assert_allclose(phi, b(np.array([x1, 0.0])), rtol=2e-14, atol=0)


def test_a_basis_of_more_rules_than_the_kernels_loop_over_is_rejected():
    from payloadctl._jit import MAX_ROWS

    three = [tuple(float(c) for c in range(300))] * 3  # 2.7e7 rules > 2**24
    with pytest.raises(ValueError, match=f"centres give 27000000 rules; allowed: at most {MAX_ROWS}"):
        GaussianBasis(centres=three, widths=1.0, components=(0, 1, 2))
    assert (
        GaussianBasis(centres=[tuple(float(c) for c in range(256))] * 3, widths=1.0, components=(0, 1, 2)).size
        == 256**3
    )


def test_row_counts_are_clamped_to_what_the_kernels_index():
    from payloadctl._jit import MAX_ROWS, row_count

    assert [row_count(v) for v in (-3.0, 0.0, 11.0, 11.9, float(MAX_ROWS), 2.0**40)] == [
        0,
        0,
        11,
        11,
        MAX_ROWS,
        MAX_ROWS,
    ]


@pytest.mark.parametrize("far", [40.0, np.nan])
def test_a_lane_far_from_the_centres_does_not_change_the_memberships_of_the_others(far):
    """Each lane's memberships are its own: a lane of a batch whose state left the recurrence's range (or is NaN,
    a diverged run) takes the exp path alone; the others keep the numbers they have in a lane of their own."""
    from payloadctl.fuzzy import basis_lanes

    b = GaussianBasis.paper(normalised=True)
    R, L = b.size, 4
    x1 = np.array([0.3, far, 1.9, 2.8])
    x = np.concatenate([x1, np.zeros(L)])
    work = np.full(2 * R * L, np.nan)
    basis_lanes(np.repeat(b.parameters(), L), x, L, work, R, work, 0, np.zeros(4 * L))  # parameters per lane
    for lane in (0, 2, 3):
        alone = np.full(2 * R, np.nan)
        basis_lanes(b.parameters(), np.array([x1[lane], 0.0]), 1, alone, R, alone, 0, np.zeros(4))
        np.testing.assert_array_equal(work[lane : R * L : L], alone[:R])
