"""The packaged DLR joint data are the thesis's Tables 5.1-5.3 and load validated."""
import math

import pytest

from ubhand_description.core.dlr_joint import default_data_file, load_dlr_joint
from ubhand_description.core.validation import ConfigError


def test_packaged_data_are_tables_5_1_and_5_3():
    d = load_dlr_joint()
    p = d.params
    assert (p.J_j, p.b_j, p.r_j, p.m_j, p.l_c, p.l) == (1.15e-2, 0.001, 0.0355, 0.541, 0.085, 0.3)
    assert (p.J_m, p.b_m, p.r_m, p.K_m) == (6.6e-5, 0.00462, 0.00755, 0.106)
    assert (p.k, p.b, p.gamma) == (14.732, 99.710, 1211.9)                    # Table 5.3
    off = d.params_offline
    assert (off.k, off.b, off.gamma) == (14.229, 98.476, 1209.5)              # Table 5.2


def test_minimum_stiffness_is_eq_5_10():
    p = load_dlr_joint().params
    # S0 = 2 gamma r_j^2 k = 2 * 1211.9 * 0.0355^2 * 14.732 = 45.0 N m/rad
    assert math.isclose(p.S0, 45.0, rel_tol=1e-3)


def test_replace_validates_like_a_file():
    p = load_dlr_joint().params
    assert p.replace(k=20.0).k == 20.0
    with pytest.raises(ConfigError, match="'J_j' = -1.0 is out of range"):
        p.replace(J_j=-1.0)
    with pytest.raises(ConfigError, match="unknown key.*'stiffness'"):
        p.replace(stiffness=1.0)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("  k: 14.732", "  k: -14.732"), "'k' = -14.732 is out of range"),
    (lambda t: t.replace("  J_j: 1.15e-2", "  J_j: heavy"), "'J_j' = 'heavy' has type str"),
    (lambda t: t + "extra_section: {}\n", "unknown section"),
    (lambda t: t.replace("  r_m: 0.00755", "  r_m: 0.00755\n  r_x: 1.0"), "unknown key.*'r_x'"),
    (lambda t: t.replace("limits:", "limitz:"), "unknown section"),
])
def test_a_broken_file_is_refused_with_the_key_and_the_fix(tmp_path, edit, message):
    path = tmp_path / "dlr.yaml"
    path.write_text(edit(default_data_file().read_text()))
    with pytest.raises(ConfigError, match=message):
        load_dlr_joint(path)


def test_a_missing_file_is_refused_by_path(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_dlr_joint(tmp_path / "none.yaml")
