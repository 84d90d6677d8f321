"""MJCF quadrotor built from vehicle parameters (PX4 SIH quadx by default, SPEC §9).

Frames (SPEC §9): MuJoCo world = (north, west, up), body = (forward, left, up); NED and FRD are
``diag(1, -1, -1)`` of those.  The vehicle is one free rigid body with an explicit inertial
(mass, diagonal inertia), four landing-leg spheres for ground contact and four rotor sites.

Rotors follow PX4's quadx numbering (FRD positions, spin seen from above):
motor 1 front-right CCW, motor 2 rear-left CCW, motor 3 front-left CW, motor 4 rear-right CW.
Each rotor is a MuJoCo ``general`` actuator on its site with a first-order filter
(``dyntype="filter"``, time constant SIH_T_TAU): control ``u`` in [0, 1] is the normalized motor
command, thrust ``T_max * act`` along body up and reaction torque ``Q_max * act`` about body z
(CCW rotors push the body clockwise seen from above).  Linear drag SIH_KDV and angular damping
SIH_KDW are the free joint's per-DOF damping (integrated implicitly by MuJoCo's Euler scheme).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sitl_stub.config import VehicleParams

__all__ = ["ROTORS_FRD", "build_mjcf", "build_model", "hover_thrust"]

# (x_sign, y_sign, spin) in FRD for PX4 quadx motors 1..4; spin +1 = CCW seen from above.
ROTORS_FRD = ((1.0, 1.0, 1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, -1.0), (-1.0, 1.0, -1.0))

LEG_RADIUS_M = 0.01


def hover_thrust(params: VehicleParams, mass_kg: float | None = None) -> float:
    """Normalized collective thrust (0..1) that balances gravity: m g / (4 T_max)."""
    mass = params.mass_kg if mass_kg is None else mass_kg
    return mass * params.gravity / (4.0 * params.max_thrust_n)


def rotor_positions_flu(params: VehicleParams) -> np.ndarray:
    """Rotor positions in the MuJoCo body frame (forward, left, up), metres, shape (4, 3)."""
    return np.array(
        [[sx * params.arm_pitch_m, -sy * params.arm_roll_m, 0.0] for sx, sy, _ in ROTORS_FRD]
    )


def build_mjcf(params: VehicleParams, mass_kg: float | None = None) -> str:
    """MJCF text of the vehicle and a ground plane; ``mass_kg`` overrides the true mass."""
    mass = params.mass_kg if mass_kg is None else mass_kg
    ixx, iyy, izz = params.inertia_kgm2
    dt = 1.0 / params.physics_rate_hz
    km = params.max_torque_nm / params.max_thrust_n
    leg_z = -(params.leg_height_m - LEG_RADIUS_M)
    legs = []
    sites = []
    acts = []
    for i, ((x, y, _), (_, _, spin)) in enumerate(zip(rotor_positions_flu(params), ROTORS_FRD)):
        legs.append(
            f'<geom name="leg{i}" type="sphere" size="{LEG_RADIUS_M}" pos="{x:.6g} {y:.6g} '
            f'{leg_z:.6g}" contype="1" conaffinity="0" mass="0"/>'
        )
        sites.append(f'<site name="rotor{i + 1}" pos="{x:.6g} {y:.6g} 0"/>')
        acts.append(
            f'<general name="motor{i + 1}" site="rotor{i + 1}" gear="0 0 1 0 0 {-spin * km:.6g}" '
            f'dyntype="filter" dynprm="{params.motor_tau_s:.6g}" gainprm="{params.max_thrust_n:.6g}" '
            f'ctrllimited="true" ctrlrange="0 1"/>'
        )
    nl = "\n        "
    return f"""<mujoco model="sitl_quadx">
  <option timestep="{dt:.9g}" gravity="0 0 {-params.gravity:.9g}" integrator="Euler"/>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" contype="1" conaffinity="1"/>
    <body name="vehicle" pos="0 0 {params.leg_height_m:.6g}">
      <joint name="free" type="free" damping="{params.drag_linear:.6g}"/>
      <inertial pos="0 0 0" mass="{mass:.9g}" diaginertia="{ixx:.9g} {iyy:.9g} {izz:.9g}"/>
        {nl.join(legs)}
        {nl.join(sites)}
    </body>
  </worldbody>
  <actuator>
    {nl.join(acts)}
  </actuator>
</mujoco>
"""


def build_model(params: VehicleParams, mass_kg: float | None = None) -> mujoco.MjModel:
    """Compile the vehicle; linear drag on the 3 translational DOFs, angular on the 3 others."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(params, mass_kg))
    model.dof_damping[0:3] = params.drag_linear
    model.dof_damping[3:6] = params.drag_angular
    return model
