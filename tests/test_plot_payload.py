"""plot_payload_estimate, checked structurally on Agg."""

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

from payloadctl.plotting.payload import plot_payload_estimate


def _result(weights=True):
    t = np.linspace(0.0, 2.0, 201)
    payload = np.where(t < 1.0, 0.35, 1.6)
    estimate = payload + 0.1 * np.exp(-5 * t)
    return SimpleNamespace(t=t, payload=payload, weights=estimate[:, None] if weights else None)


def test_plot_payload_estimate_draws_the_estimate_against_the_true_payload():
    r = _result()
    fig = plot_payload_estimate(r, title="estimate")
    assert isinstance(fig, Figure)
    top, bottom = fig.get_axes()
    lines = {line.get_label(): line for line in top.get_lines()}
    np.testing.assert_array_equal(lines["true payload m(t)"].get_ydata(), r.payload)
    np.testing.assert_array_equal(lines["estimate m_hat(t)"].get_ydata(), r.weights[:, 0])
    np.testing.assert_allclose(bottom.get_lines()[0].get_ydata(), r.weights[:, 0] - r.payload)
    assert top.get_ylabel() == "payload (kg)" and bottom.get_xlabel() == "time (s)"
    assert fig._suptitle.get_text() == "estimate"


def test_plot_payload_estimate_on_given_axes():
    fig = Figure()
    ax = fig.subplots()
    assert plot_payload_estimate(_result(), ax=ax) is fig
    assert len(ax.get_lines()) == 2


@pytest.mark.parametrize(
    ("result", "kwargs", "match"), [(_result(False), {}, "record_weights"), (_result(), {"index": 1}, r"index=1")]
)
def test_plot_payload_estimate_refuses(result, kwargs, match):
    with pytest.raises(ValueError, match=match):
        plot_payload_estimate(result, **kwargs)
