"""Array layouts shared by the compiled parts: named components, one place.

Every kernel array is plain float64 (int64 for ``status``) with leading axes (batch,
vehicle). The names below give the meaning of the last axis; compiled parts index with the
offsets here (numba freezes them as constants).
"""

from __future__ import annotations

#: State components of every vehicle; z_u and z_ψ are the autopilot's integrator states.
STATE = ("x", "y", "psi", "u", "v", "r", "z_u", "z_psi")
#: Per-hunter signals recorded beside the state: hunting errors, desired body velocity and
#: heading, inputs.
SIGNALS = ("e_l", "e_alpha", "u_d", "v_d", "psi_d", "tau1", "tau3")
#: Invader signals computed at every evaluation: earth-frame velocity over ground and its
#: acceleration, heading (NaN: along the course through the water, resolved only where it
#: is recorded), velocity through the water.
INVADER_SIGNALS = ("vx", "vy", "ax", "ay", "psi", "wx", "wy")
#: What is recorded of the invader: position, heading, earth-frame velocity.
INVADER_RECORD = ("x", "y", "psi", "vx", "vy")
#: The per-scenario environment row: current, actuator limits, safety filter, sensing.
ENV = (
    "current_vx", "current_vy", "current_ax", "current_ay", "current_omega", "current_phase",
    "tau1_max", "tau3_max",
    "safety_radius", "safety_gamma",
    "sense_every", "sense_sigma", "sense_q",
)  # fmt: skip
CURRENT, LIMITS, SAFETY, SENSE = 0, 6, 8, 10
#: Gains row: surge PID, heading PID, model-based autopilot (k_u, ω_ψ, ζ_ψ).
GAINS = ("kpu", "kiu", "kdu", "kpp", "kip", "kdp", "model_ku", "model_omega", "model_zeta")
#: Online statistics per scenario (float): closest hunter–hunter distance [m], peak |τ1|
#: [N], peak |τ3| [N·m], total path length of all hunters [m], steps with a saturated input.
STATS = ("min_separation", "peak_tau1", "peak_tau3", "path_length", "saturated_steps")
#: Integer bookkeeping per scenario.
STATUS = (
    "code", "fail_step", "fail_vehicle", "last_unsettled_step", "settled_since", "capture_step",
)  # fmt: skip
#: Tolerances row: settling thresholds on max|e_l| [m], max|e_α| [rad]; capture hold [steps].
TOL = ("distance", "bearing", "hold_steps")
