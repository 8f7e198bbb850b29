"""A rigid body against potential flow (demps.validation.coupling): the
added mass of Wu's floating block heaved deep under water."""

import math

import numpy as np

from demps.validation import coupling


def test_the_heave_fit_recovers_an_added_mass_and_a_damping():
    t = np.linspace(0.6, 2.0, 700)
    om = 2 * math.pi / 0.4
    a, v = -0.002 * om ** 2 * np.sin(om * t), 0.002 * om * np.cos(om * t)
    ma, c, f0, resid = coupling.fit_heave(t, 11.3 - 2.5 * a - 7.0 * v, 0.002, 0.4)
    assert abs(ma - 2.5) < 1e-9 and abs(c - 7.0) < 1e-9 and abs(f0 - 11.3) < 1e-9 and resid < 1e-9


def test_the_dipole_is_the_disk_velocity_on_its_surface_normal():
    # On r = R the normal velocity of the PF dipole is the disk's, U sin(theta).
    th = np.linspace(0, 2 * math.pi, 13)
    dx = 0.01 * np.column_stack([np.cos(th), np.sin(th)])
    u = coupling.dipole_velocity(dx, 0.01, 0.3)
    assert np.allclose((u * dx).sum(axis=1) / 0.01, 0.3 * np.sin(th), atol=1e-12)


def test_a_heaved_block_has_the_added_mass_of_potential_flow():
    # Small amplitude (KC = 0.26): the force in phase with the acceleration
    # is potential flow's added mass (2.79 kg/m in this tank). Measured
    # -1.1 % here (l0 = 4 mm, two periods of 0.3 s); the validation's longer
    # record gives +3.2 % at 4 mm and +4.9 % at 2 mm, and scatters by a few
    # per cent with the step sequence: 5 % is what the scheme holds at both.
    r = coupling.heave(0.004, period=0.3, periods=2)
    assert abs(r.pf_free / r.pf_lid - 1) < 0.005
    assert abs(r.added_mass_error) < 0.05, r
    # The mean force is the buoyancy (Archimedes) to the heave's noise.
    assert abs(r.mean_force - 1) < 0.01, r
