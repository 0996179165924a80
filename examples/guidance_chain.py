"""Demo of the guidance chain: Hill frame -> orbitAxisSpin -> tracking error, and opNavPoint.

Run: ``python examples/guidance_chain.py``. Prints the attitude and rate errors of a
spacecraft held inertially fixed while its reference spins about the nadir axis,
and the opNavPoint guidance for a planet heading seen from a camera.
"""

import numpy as np

from attitude_gym.guidance import OpNavPoint, OrbitAxisSpin, attitude_tracking_error, hill_point
from attitude_gym.guidance.kinematics import mrp_principal_angle

MU_EARTH = 3.986004418e14  # [m^3/s^2]


def main() -> None:
    """Print a short table of guidance outputs."""
    a = 7.0e6  # circular orbit radius [m]
    n = np.sqrt(MU_EARTH / a**3)  # mean motion [rad/s]
    sigma_BN = np.array([0.1, -0.2, 0.3])
    omega_BN_B = np.zeros(3)
    spin = OrbitAxisSpin(o_spin=0, b_spin=2, omega_spin=np.deg2rad(1.0))

    print("orbitAxisSpin: body axis 2 onto the Hill frame's i_r, spinning at 1 deg/s")
    print(f"{'t [s]':>8} {'spin angle [deg]':>17} {'attitude error [deg]':>21} {'|omega_BR| [deg/s]':>19}")
    for k in range(7):
        t = 10.0 * k
        r = a * np.array([np.cos(n * t), np.sin(n * t), 0.0])
        v = a * n * np.array([-np.sin(n * t), np.cos(n * t), 0.0])
        ref0 = hill_point(r, v)
        if k == 0:
            spin.reset(sigma_BN, ref0)
        ref = spin.update(ref0, 0.0 if k == 0 else 10.0)
        guid = attitude_tracking_error(sigma_BN, omega_BN_B, ref)
        err = np.degrees(mrp_principal_angle(guid.sigma_BR))
        print(f"{t:8.1f} {np.degrees(spin.spin_angle):17.3f} {err:21.3f} {np.degrees(np.linalg.norm(guid.omega_BR_B)):19.4f}")

    print("\nopNavPoint: camera axis +b3, planet heading measured in the body frame")
    nav = OpNavPoint([0, 0, 1], small_angle=np.deg2rad(0.01), omega_RN_B=[0, 0, 0.1])
    for heading, valid in [((1, 0, 0), True), ((0, 1, 1), True), ((0, 0, 5), True), ((0, 0, -1), True), ((1, 0, 0), False)]:
        guid = nav.update(heading, [0.01, 0.5, -0.2], valid=valid)
        err = np.degrees(mrp_principal_angle(guid.sigma_BR))
        print(
            f"  heading {heading!s:>12} valid={valid!s:5}  error {err:7.2f} deg  sigma_BR {np.round(guid.sigma_BR, 4)}"
            f"  omega_RN_B {guid.omega_RN_B}"
        )


if __name__ == "__main__":
    main()
