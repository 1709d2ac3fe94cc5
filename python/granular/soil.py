"""The blade-force models of ``granular soil``, with the same numbers (one Rust function serves
both): each returns a dict of ``Fx``, ``Fy``, ``F``, ``Fn``, ``Fs`` [N], ``Kp``,
``rupture_angle_deg``, ``application_height`` [m], ``rupture_line`` and the model's own results.

Parameters (keywords, SI, angles in degrees; defaults: the thesis's corn against a vertical
steel blade, h = B = 0.2 m): ``phi_deg``, ``delta_deg``, ``alpha_deg``, ``depth``, ``width``,
``density``, ``cohesion``, ``adhesion``, ``surcharge``, ``velocity``, ``heave``, ``k_lateral``,
``gravity``. Forces are those of the blade on the material.
"""

from ._granular import soil as _soil

__all__ = ["rankine", "coulomb", "perumpral", "logspiral", "characteristics", "dynamic", "MODELS"]

MODELS = ("rankine", "coulomb", "perumpral", "logspiral", "characteristics", "dynamic")


def rankine(**params):
    """Rankine's passive pressure."""
    return _soil("rankine", params)


def coulomb(**params):
    """Coulomb's plane wedge."""
    return _soil("coulomb", params)


def perumpral(**params):
    """Perumpral's wedge with side wedges and the inertial term."""
    return _soil("perumpral", params)


def logspiral(**params):
    """Ohde's log-spiral (a ``note`` key when it degenerates to a plane)."""
    return _soil("logspiral", params)


def characteristics(**params):
    """Sokolovski's method of characteristics."""
    return _soil("characteristics", params)


def dynamic(**params):
    """Coulomb's wedge with the inertial term (and Bohatier-Nouguier's split when it applies)."""
    return _soil("dynamic", params)
