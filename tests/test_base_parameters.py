"""Base parameters: chosen from the model's structure, with units, impossible values flagged."""

import numpy as np
import pytest
from test_friction import M_TRUE, simulated

from rrp_arm.arm.model import with_payload
from rrp_arm.study.base_parameters import NAMES, structure
from rrp_arm.study.identify import Recording, identify


@pytest.fixture(scope="module")
def log(arm):
    return simulated(arm, np.arange(3001) * 1e-3)


def test_the_structure_is_the_models_and_its_signs_hold_for_the_arm(arm):
    s = structure(arm.model)
    assert len(s.independent) == 12  # the rank of the regressor at any state of this arm
    assert NAMES.index("m_d3") in s.independent
    # Every combination that is positive for all random physical arms is positive for this one.
    pi = np.concatenate(
        [i.toDynamicParameters() for i in list(with_payload(arm, M_TRUE).model.inertias)[1:]]
    )
    beta = pi[s.independent] + s.K @ pi[s.dependent]
    assert (
        np.all(beta[s.positive] > 0.0)
        and s.positive[list(s.independent).index(NAMES.index("m_d3"))]
    )


def test_the_names_do_not_change_with_noise_and_each_has_a_unit(arm, log):
    t, q, _, tau = log
    clean = identify(arm, Recording(t, q, tau))
    rng = np.random.default_rng(0)
    noisy = identify(
        arm, Recording(t, q + rng.normal(0, 1e-5, q.shape), tau + rng.normal(0, 0.01, q.shape))
    )
    assert list(noisy.base_parameters) == list(clean.base_parameters)
    units = {name: value[3] for name, value in clean.base_parameters.items()}
    assert (units["m_d3"], units["mz_d3"], units["Izz_theta2"]) == ("kg", "kg·m", "kg·m²")
    heavy = with_payload(arm, M_TRUE).model
    m_d3 = clean.base_parameters["m_d3"]
    assert m_d3[0] == pytest.approx(heavy.inertias[3].mass, rel=1e-6) and m_d3[2] == "m_d3"
    assert not clean.implausible


def test_a_negative_mass_is_flagged(arm, log):
    t, q, _, tau = log
    impossible = r"physically impossible estimates .*m_d3 = -[0-9.]+ kg"
    with pytest.warns(UserWarning, match="payload estimate M = -"):  # efforts of the wrong sign
        with pytest.warns(UserWarning, match=impossible):
            result = identify(arm, Recording(t, q, -tau))
    assert any(entry.startswith("m_d3 = -") for entry in result.implausible)
