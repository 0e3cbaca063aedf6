"""Simulate the seed's pitch-10 case under both gravity-moment forms and compare them.

    python examples/compare_equation_forms.py

The consistent form (chuteviz's default) damps the 10 deg offset by ~45 km and stays damped;
the seed's printed Q equation makes the pitch plane statically unstable once the canopy's
apparent mass exceeds the system mass (~11 km), and the system diverges before landing.
"""

import numpy as np

import chuteviz

for form in ("consistent", "as-published"):
    traj = chuteviz.simulate(chuteviz.load_case("pitch-10", equations=form))
    s = traj.summary()
    low = traj.altitude_m < 10000.0
    print(f"{form:>12}: lands after {s.descent_time_s:7.1f} s at {s.impact_speed_m_s:5.2f} m/s; "
          f"max alpha_tot below 10 km = "
          f"{np.degrees(traj.total_angle_of_attack_rad[low]).max():8.3g} deg")
