"""granshear: rheology of a sheared dilute granular gas with velocity-dependent restitution.

Reproduces and extends Kikuchi, Kobayashi & Takada, "Discontinuous change of viscosity in a sheared
granular gas with velocity-dependent restitution" (arXiv:2603.19605).

Units (the only place they are documented; every module uses them)
------------------------------------------------------------------
Inside the code m = d = v_c = 1: mass m, diameter d and the threshold impact speed v_c of the
restitution law are the units of mass, length and velocity. Time is in d / v_c. Every quantity is
reduced and is named after its physics symbol:

============  =======================  ===============================================
name          symbol                   unit
============  =======================  ===============================================
``T``         T* = T / (m v_c^2)       granular temperature (P_aa / 3n)
``dT``        ΔT* = ΔT / (m v_c^2)     anisotropy (P_xx − P_yy) / n
``gamma_dot`` γ̇* = γ̇ d / v_c            shear rate
``eta``       η* = η d^2 / (m v_c)     shear viscosity, −P_xy / γ̇
``P_xy``      P_xy* = P_xy d^3/(m v_c^2) shear stress (negative in steady shear)
``n``         n* = n d^3 = 6 φ / π     number density
``phi``       φ                        volume fraction (default 0.01)
``zeta``      ζ* = ζ d / v_c           cooling rate
``nu``        ν* = ν d / v_c           Grad's effective collision frequency
============  =======================  ===============================================

The paper writes η* = η d²/(m v_c²), which is not dimensionless; η d²/(m v_c) is, and is used here.
Flow is along x, the velocity gradient along y, vorticity along z: u = γ̇ y e_x, and the peculiar
velocity is V = v − γ̇ y e_x. In the MD box (y in [0, L)) y is measured from the mid-plane,
u = γ̇ (y − L/2) e_x: the frame in which the box has no mean flow (fewer cell crossings; the
physics is Galilean invariant).

Modules
-------
restitution  the step law e(v_n) (constant e as e1 = e2), shared by theory, MD and DSMC
theory       Ω integrals, ζ, ν, Grad's steady state as a function of T, Bagnold asymptotes, the
             fold root finder; the time-dependent moment equations and their stability
sshape       fold points, bistable window, branches, phase boundary in (e1, e2)
dynamics     Grad's moment equations in time: imposed shear rate or stress, ramps (hysteresis)
enskog       Grad's method for the Enskog equation: the same at finite density
edmd         event-driven molecular dynamics with Lees–Edwards boundaries
dsmc         direct simulation Monte Carlo of the homogeneous shear flow (Boltzmann limit)
drive        what every engine's run does: sample loop, error target, N from the accuracy, result
control      stress controller and shear-rate ramps for the runs
checkpoint   atomic checkpoints of a run and resume
stats        block averages, steady-state detection, error bars
io           atomic writes and provenance
"""

__version__ = "0.1.0"
