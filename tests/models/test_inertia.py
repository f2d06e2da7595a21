"""check_inertia_tensor (dfl.models.inertia): what it accepts, returns and refuses, by hand."""

import numpy as np
import pytest

from dfl.models.inertia import check_inertia_tensor


def test_returns_the_mass_the_com_and_the_symmetric_tensor():
    m, c, I = check_inertia_tensor("l", "2.5", [0.1, -0.2, 0.3], [[2.0, 0.3e-12, 0.1], [0.1e-12, 3.0, 0.0],
                                                                   [0.1, 0.0, 4.0]])
    assert m == 2.5 and isinstance(m, float)
    np.testing.assert_array_equal(c, [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(I, [[2.0, 0.2e-12, 0.1], [0.2e-12, 3.0, 0.0], [0.1, 0.0, 4.0]])
    _, _, D = check_inertia_tensor("l", 0, (0, 0, 0), (1.0, 2.0, 3.0))
    np.testing.assert_array_equal(D, np.diag([1.0, 2.0, 3.0]))


@pytest.mark.parametrize("mass, match", [("heavy", r"link3\.mass must be a number \(kg\), got 'heavy'"),
                                         (None, r"link3\.mass must be a number"),
                                         (-1e-9, r"link3\.mass must be a finite number >= 0 kg, got -1e-09"),
                                         (np.inf, "finite number >= 0 kg, got inf"),
                                         (np.nan, "finite number >= 0 kg, got nan")])
def test_bad_masses(mass, match):
    with pytest.raises(ValueError, match=match):
        check_inertia_tensor("link3", mass, (0, 0, 0), (1, 1, 1))


@pytest.mark.parametrize("com", [(0, 0), (0, 0, 0, 0), (0, np.nan, 0), (np.inf, 0, 0), [[0, 0, 0]]])
def test_bad_centres_of_mass(com):
    with pytest.raises(ValueError, match=r"l\.com must be 3 finite numbers \(m\)"):
        check_inertia_tensor("l", 1, com, (1, 1, 1))


@pytest.mark.parametrize("inertia", [(1, 1), np.eye(2), np.ones((3, 4)), (1, np.nan, 1), np.full((3, 3), np.inf)])
def test_bad_inertia_shapes_and_values(inertia):
    with pytest.raises(ValueError, match=r"l\.inertia must be 3 principal moments or a 3x3 tensor of finite"):
        check_inertia_tensor("l", 1, (0, 0, 0), inertia)


def test_tolerances_scale_with_the_largest_entry_only_above_one():
    # max(1, max|I|): for a small tensor (0.01) the tolerances stay 1e-12 absolute
    check_inertia_tensor("l", 1, (0, 0, 0), (0.01, 0.01, -0.9e-12))
    with pytest.raises(ValueError, match="positive semi-definite"):
        check_inertia_tensor("l", 1, (0, 0, 0), (0.01, 0.01, -1.1e-12))
    with pytest.raises(ValueError, match="symmetric"):
        check_inertia_tensor("l", 1, (0, 0, 0), [[0.01, 1.1e-12, 0], [0, 0.01, 0], [0, 0, 0.01]])
    # a tensor of 1e3: 1e-9; the asymmetry test is on |I - I^T| (either off-diagonal side)
    check_inertia_tensor("l", 1, (0, 0, 0), [[1e3, 0, 0], [0.9e-9, 1e3, 0], [0, 0, 1e3]])
    with pytest.raises(ValueError, match="symmetric"):
        check_inertia_tensor("l", 1, (0, 0, 0), [[1e3, 0, 0], [1.1e-9, 1e3, 0], [0, 0, 1e3]])
    # the asymmetry is absolute, not relative to the entries: 0.5 against 0.4 is refused
    with pytest.raises(ValueError, match="symmetric"):
        check_inertia_tensor("l", 1, (0, 0, 0), [[1, 0.5, 0], [0.4, 1, 0], [0, 0, 1]])
    # a negative off-diagonal term that makes the tensor indefinite: eigenvalues 1 +- 2
    with pytest.raises(ValueError, match=r"smallest principal moment is -1 kg\*m\^2"):
        check_inertia_tensor("l", 1, (0, 0, 0), [[1, -2, 0], [-2, 1, 0], [0, 0, 1]])
