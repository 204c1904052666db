"""Response envelopes against the analytic tangent of the hypoplastic level.

On the hypoplastic level ``d sigma/dt = L v + N |v_s|`` exactly (degree-one
homogeneous in the strain rate). ``L`` and ``N`` are computed here independently
of the probes, from the kernel's analytic derivative ``J = d sigma_dot/d v``
(``evaluate(..., need_J=True)``): ``J(v) = L + N g^T`` with ``g = v*/|v_s|``, so
``L = (J(v) + J(-v))/2`` and ``N = (J(v) - J(-v)) g / 2``.
"""

import math
from functools import cache

import numpy as np
import pytest

from conftest import protocol_text
from gsh_lab.envelope import SQRT2, fit_ellipse, response_envelope, state_after
from gsh_lab.errors import InputError
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.scene.build import build_scene

SAMPLES = """
dense:
  density: {density_ratio: 0.92}
  stress: {isotropic: 500 kPa}
"""
STAGES = """
- name: shear
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 2 %}]
"""


@cache
def _scene():
    text = protocol_text(SAMPLES, STAGES, solver="{rtol: 1e-9, method: LSODA}")
    return build_scene(parse_protocol_text(text, "t.yaml"))


def _deviator_norm(v):
    m = sum(v) / 3.0
    return math.sqrt(sum((a - m) ** 2 for a in v))


def _tangent(kernel, y):
    """L (3x3) and N (3,) of the hypoplastic stress rate at state y, from J alone."""
    c = kernel.prepare(list(y))
    v = [0.3e-4, 0.2e-4, -1e-4]  # tension-positive, with a deviator
    Jp = np.array(kernel.evaluate(c, v, True)[2], dtype=float)
    Jm = np.array(kernel.evaluate(c, [-a for a in v], True)[2], dtype=float)
    m = sum(v) / 3.0
    g = np.array([a - m for a in v]) / _deviator_norm(v)
    return 0.5 * (Jp + Jm), 0.5 * (Jp - Jm) @ g


def _tangent_response(L, N, d_axial, d_radial):
    """Stress increment (axial, radial) of the compression-positive strain increment."""
    v = [-d_radial, -d_radial, -d_axial]  # tension-positive inside
    ds = L @ v + N * _deviator_norm(v)
    return np.array([ds[2], 0.5 * (ds[0] + ds[1])])


@pytest.mark.parametrize("after", [None, "shear"])
def test_stress_rate_is_L_v_plus_N_abs_vs(after):
    """The premise, checked on the kernel itself: sigma_dot(v) = L v + N |v_s| exactly."""
    scene = _scene()
    plan = scene.samples[0]
    kernel = scene.level.kernel(plan.x0)
    y = state_after(scene, plan, after)
    L, N = _tangent(kernel, y)
    c = kernel.prepare(list(y))
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = list(rng.normal(size=3) * 1e-4)
        sdot = np.array(kernel.evaluate(c, v, False)[1], dtype=float)
        ref = L @ v + N * _deviator_norm(v)
        assert np.abs(sdot - ref).max() < 1e-9 * np.abs(ref).max()


@pytest.mark.parametrize("after", [None, "shear"])
def test_probes_converge_to_the_analytic_tangent(after):
    scene = _scene()
    plan = scene.samples[0]
    kernel = scene.level.kernel(plan.x0)
    L, N = _tangent(kernel, state_after(scene, plan, after))
    errors = []
    for size in (1e-5, 1e-6):
        env = response_envelope(scene, "dense", after, directions=16, size=size)
        assert env.ok
        ref = np.array([_tangent_response(L, N, *p) for p in env.probe])
        scale = np.abs(ref).max()
        err = np.abs(env.response - ref).max() / scale
        errors.append(err)
        # the probe's own state change makes the error first order in its size
        assert err < 2e3 * size, (size, err)
    assert 5 < errors[0] / errors[1] < 20, errors  # first-order convergence


@pytest.mark.parametrize("after", [None, "shear"])
def test_centre_is_offset_by_N_abs_ds(after):
    """Opposite probes do not cancel: their mean response is N |d_s| (not zero)."""
    scene = _scene()
    plan = scene.samples[0]
    kernel = scene.level.kernel(plan.x0)
    L, N = _tangent(kernel, state_after(scene, plan, after))
    size = 1e-6
    env = response_envelope(scene, "dense", after, directions=24, size=size)
    half = len(env.theta) // 2
    mean = 0.5 * (env.response[:half] + env.response[half:])  # theta and theta + pi
    ref = np.array([0.5 * (_tangent_response(L, N, *p) + _tangent_response(L, N, *(-p)))
                    for p in env.probe[:half]])
    linear = np.array([_tangent_response(L, 0 * N, *p) for p in env.probe[:half]])
    scale = np.abs(linear).max()
    assert np.abs(mean - ref).max() < 2e3 * size * scale
    assert np.abs(ref).max() > 0.02 * scale  # a real offset, far above the probe error
    # the offset is N |d_s|: smallest near the isotropic probe, largest for the most
    # deviatoric one
    dev = [abs(p[0] - p[1]) for p in env.probe[:half]]
    size_of = np.hypot(*ref.T)
    assert np.argmin(size_of) == np.argmin(dev) and np.argmax(size_of) == np.argmax(dev)


def test_isotropic_state_envelope_is_nearly_an_ellipse_centred_off_the_origin():
    env = response_envelope(_scene(), "dense", None, directions=36, size=1e-6)
    el = env.ellipse
    assert el is not None
    # two half-ellipses (L + N g) d and (L - N g) d joined on the isotropic axis: a single
    # ellipse fits to a few percent here (measured 5.4 %), not exactly: |d_s| is not the
    # probe's norm
    assert el.residual < 0.08, el.residual
    assert math.hypot(*el.centre) > 0.05 * el.semi_axes[1]
    # the responses are mirror-symmetric about the isotropic axis (sqrt 2, 1): L is isotropic
    # there and N |d_s| points along it; so are the fitted centre and major axis (up to the
    # probe grid, which is not symmetric about that axis)
    iso = math.atan2(1.0, SQRT2)
    assert el.orientation == pytest.approx(iso, abs=1e-4)
    assert math.atan2(-el.centre[1], -el.centre[0]) == pytest.approx(iso, abs=1e-4)


def test_ellipse_fit_recovers_a_known_ellipse():
    t = np.linspace(0, 2 * np.pi, 17, endpoint=False)
    a, b, phi, cx, cy = 3.0, 1.2, 2.0, -4.0, 7.0
    x = a * np.cos(t)
    y = b * np.sin(t)
    pts = np.column_stack([cx + x * np.cos(phi) - y * np.sin(phi),
                           cy + x * np.sin(phi) + y * np.cos(phi)])
    el = fit_ellipse(pts)
    assert el.centre == pytest.approx((cx, cy), abs=1e-9)
    assert el.semi_axes == pytest.approx((a, b), rel=1e-9)
    assert el.orientation == pytest.approx(phi % math.pi, abs=1e-9)
    assert el.residual < 1e-12
    bumped = pts * (1 + 0.05 * np.cos(3 * t))[:, None]
    assert fit_ellipse(bumped).residual > 1e-3


def test_stress_probes_invert_strain_probes():
    """Second path: a stress probe along the response of a strain probe gives that strain
    probe back (to first order in the probe size)."""
    from gsh_lab.envelope import probe

    scene = _scene()
    strain = response_envelope(scene, "dense", None, directions=8, size=1e-6)
    kernel = scene.level.kernel(scene.samples[0].x0)
    for n in range(8):
        da, dr = strain.response[n]  # the stress increment this strain probe produced
        ra, rr, status, _ = probe(scene, kernel, scene.samples[0].y0, "stress", da, dr, 1e4)
        assert status == "completed"
        assert np.allclose([ra, rr], strain.probe[n], rtol=0, atol=2e-3 * 1e-6)
    stress = response_envelope(scene, "dense", None, directions=8, size=5e3, space="stress")
    assert stress.ok and stress.ellipse is not None


def test_bad_requests_are_located():
    scene = _scene()
    with pytest.raises(InputError, match="no stage named 'nope'"):
        response_envelope(scene, "dense", "nope")
    with pytest.raises(InputError, match="no sample named"):
        response_envelope(scene, "loose")
    with pytest.raises(InputError, match="at least 5 directions"):
        response_envelope(scene, "dense", directions=3)
    with pytest.raises(InputError, match="probe space"):
        response_envelope(scene, "dense", space="volume")
