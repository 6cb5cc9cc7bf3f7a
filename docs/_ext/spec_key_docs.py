"""What each spec key means, keyed by (table anchor, key) as :mod:`spec_keys` walks the schema.

The keys, kinds, defaults and bounds on the page come from ``appell.spec``; this file only says
what a key is for.  The docs build warns (fails under ``-W``) about a key of the schema missing
here and about an entry here that the schema no longer reads.  Units are SI, angles radians.
"""

_COORD_FREE = {
    "mode": '``"free"`` (the default): a dynamic coordinate integrated by the simulation.',
    "initial": "Initial value (rad or m).",
    "initial_rate": "Initial rate (rad/s or m/s).",
}

DOCS = {
    # top level
    ("spec-top", "name"): "Identifier of the model: names the C symbols, the library and the output files.",
    ("spec-top", "gravity"): "Gravity in the base frame, m/s²; a runtime parameter (``gravity_x``, ``_y``, ``_z``).",
    ("spec-top", "simulate"): "The run that ``appell simulate`` does: see :ref:`spec-simulate`.",
    ("spec-top", "link"): "The links from the base outwards, one ``[[link]]`` table each: see :ref:`spec-link`.",
    ("spec-top", "controller"): "Feedback laws evaluated in C during a simulation, one ``[[controller]]`` table "
                                "each: see :ref:`spec-controller`.",
    # [simulate]
    ("spec-simulate", "t_end"): "End time of the run, s.",
    ("spec-simulate", "method"): "Integrator: ``dopri5``, ``radau5`` and ``rk4`` (also ``RK4``) run in C; the "
                                 "others are scipy's ``solve_ivp`` methods.",
    ("spec-simulate", "rtol"): "Relative tolerance of an adaptive method.",
    ("spec-simulate", "atol"): "Absolute tolerance of an adaptive method.",
    ("spec-simulate", "dt"): "Fixed step of ``rk4``, s.",
    ("spec-simulate", "samples"): "Number of output samples of the run.",
    # [[link]]
    ("spec-link", "name"): "Link name; prefixes its coordinates (``<link>.q``, ``<link>.eta``), points and "
                           "parameters. Unique in the spec.",
    ("spec-link", "joint"): '``"R"`` (revolute about the collar z axis), ``"P"`` (prismatic along the collar x '
                            'axis), ``"RP"`` (both) or ``"fixed"``.',
    ("spec-link", "offset"): "Constant placement of the collar frame in the parent's tip frame (or the base): "
                             "see :ref:`spec-link-offset`.",
    ("spec-link", "revolute"): "The revolute coordinate ``q``: free, prescribed or locked "
                               "(:ref:`spec-link-revolute-free`, :ref:`spec-link-prescribed`, "
                               ":ref:`spec-link-locked`).",
    ("spec-link", "prismatic"): "The prismatic coordinate ``eta`` (slides the link's material along collar x): "
                                "free, prescribed or locked.",
    ("spec-link", "length"): "Total beam length ``L``, m.",
    ("spec-link", "front_length"): "Collar-to-tip distance ``l0`` at ``eta = 0``, m; the front length is "
                                   "``l = front_length + eta`` and the tail behind the collar ``L - l``.",
    ("spec-link", "beam"): "Beam theory: rigid, Euler–Bernoulli or Timoshenko (the latter needs "
                           "``shear_modulus`` and ``shear_coefficient``).",
    ("spec-link", "body"): "A rigid link given as a lumped body (instead of ``material`` and ``section``).",
    ("spec-link", "material"): "Material of a beam (rigid or flexible): density and elastic moduli.",
    ("spec-link", "section"): "Cross-section of a beam: area and second moments.",
    ("spec-link", "payload"): "A rigid body at the front tip (the deformed tip of a flexible link).",
    ("spec-link", "tip_load"): "A constant wrench at the tip frame, in the tip frame.",
    ("spec-link", "modes"): "Assumed modes per bending direction (local y: ``v``, local z: ``w``), 1 to 6 for "
                            "a flexible beam.",
    ("spec-link", "basis"): "Mode basis of the front section: loaded-tip eigenfunctions (default), clamped–free "
                            "modes, or clamped–free modes with the static tip-force and tip-moment shapes "
                            "(:doc:`/theory/flexible`).",
    ("spec-link", "tail"): "The section behind the collar: none, rigid or flexible; a beam that slides needs "
                           "one so that its mass is kept.",
    ("spec-link", "rotary_inertia"): "Rotary inertia of the cross-sections (always on for Timoshenko).",
    ("spec-link", "stiffening"): "Geometric stiffening: ``true`` is the consistent inextensible beam; "
                                 "``\"second-order\"`` and ``\"exact-map\"`` are kept for comparison; ``false`` "
                                 "leaves it out (:doc:`/theory/stiffening`).",
    ("spec-link", "damping"): "Kelvin–Voigt and air damping of a flexible beam: see :ref:`spec-link-damping`.",
    ("spec-link", "transmission"): "Drive models per joint part, ``{ revolute = {...}, prismatic = {...} }``: "
                                   "see :ref:`spec-link-transmission`.",
    ("spec-link", "friction"): "Joint friction per joint part: see :ref:`spec-link-friction`.",
    ("spec-link", "points"): "Named points fixed in the link's tip frame, ``{ tool0 = [x, y, z] }`` (m); they "
                             "join ``model.points`` as ``<link>.<point>`` with runtime parameters "
                             "``<link>.<point>_x`` ...",
    # offset
    ("spec-link-offset", "xyz"): "Translation, m.",
    ("spec-link-offset", "rpy"): "Rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rad; enters the model as the nine "
                                 "entries ``<link>.offset_R11`` ... ``R33``.",
    ("spec-link-offset", "constant"): "Compile the offset in as numbers (the zeros and ones of a "
                                      "Denavit–Hartenberg placement fold away) instead of runtime parameters.",
    # coordinates
    **{("spec-link-revolute-free", k): v for k, v in _COORD_FREE.items()},
    ("spec-link-revolute-free", "torque"): "Input torque on the joint (N m): a profile or a number; on the motor "
                                           "of a flexible transmission.",
    **{("spec-link-prismatic-free", k): v for k, v in _COORD_FREE.items()},
    ("spec-link-prismatic-free", "force"): "Input force on the joint (N): a profile or a number; on the motor of "
                                           "a flexible transmission.",
    ("spec-link-locked", "mode"): '``"locked"``: the coordinate stays at its initial value.',
    ("spec-link-locked", "initial"): "The value it is locked at (rad or m).",
    ("spec-link-prescribed", "mode"): '``"prescribed"``: the coordinate follows a profile with exact '
                                      "derivatives; inverse dynamics gives the effort that realises it.",
    ("spec-link-prescribed", "profile"): "The profile's name; its keys follow in the same table.",
    # body, material, section, payload, tip load, damping
    ("spec-link-body", "mass"): "Mass, kg.",
    ("spec-link-body", "com"): "Centre of mass in the collar frame at ``eta = 0``, m.",
    ("spec-link-body", "inertia"): "Inertia tensor entries about the centre of mass, kg m².",
    ("spec-link-material", "density"): "Density, kg/m³.",
    ("spec-link-material", "youngs_modulus"): "Young's modulus, Pa (needed by a flexible beam).",
    ("spec-link-material", "shear_modulus"): "Shear modulus, Pa (needed by a Timoshenko beam).",
    ("spec-link-material", "shear_coefficient"): "Timoshenko shear coefficient κ (5/6 for a rectangle).",
    ("spec-link-section", "area"): "Cross-section area, m².",
    ("spec-link-section", "Iy"): "Second moment about local y, m⁴: bends the beam in local z (``w``).",
    ("spec-link-section", "Iz"): "Second moment about local z, m⁴: bends the beam in local y (``v``).",
    ("spec-link-payload", "mass"): "Mass, kg.",
    ("spec-link-payload", "inertia"): "Inertia tensor entries as for a body, kg m², in the tip frame.",
    ("spec-link-tip-load", "force"): "Force, N, at the tip frame's origin, in the tip frame (it turns with the link).",
    ("spec-link-tip-load", "moment"): "Moment, N m, in the tip frame.",
    ("spec-link-damping", "kelvin_voigt"): "Kelvin–Voigt coefficient, s: scales the strain-rate terms of the "
                                           "strain energy.",
    ("spec-link-damping", "air"): "Air damping, N s/m²: a distributed force against the transverse velocity of "
                                  "the beam relative to its collar frame.",
    # joint models
    ("spec-link-transmission", "rotor_inertia"): "Rotor inertia ``J_r`` (kg m²); a rigid transmission adds "
                                                 "``n² J_r`` to the joint.",
    ("spec-link-transmission", "gear_ratio"): "Gear ratio ``n``.",
    ("spec-link-transmission", "stiffness"): "Transmission stiffness ``K`` (N m/rad or N/m, joint side); given, "
                                             "the motor gets its own coordinate ``<link>.q_motor`` / "
                                             "``<link>.eta_motor``.",
    ("spec-link-transmission", "damping"): "Transmission damping ``C`` across the motor–joint difference.",
    ("spec-link-transmission", "backlash"): "Backlash dead zone of a flexible transmission: see "
                                            ":ref:`spec-link-backlash`.",
    ("spec-link-transmission", "motor_initial"): "Initial motor coordinate (default: the joint's).",
    ("spec-link-transmission", "motor_initial_rate"): "Initial motor rate (default: the joint's).",
    ("spec-link-backlash", "half_width"): "Half-width ``alpha`` of the gap (rad or m).",
    ("spec-link-backlash", "stiffness"): "Stiffness ``k_b`` inside the gap (0: a free gap).",
    ("spec-link-friction", "coulomb"): "Coulomb level ``F_c``.",
    ("spec-link-friction", "static"): "Static level ``F_s`` (≥ ``coulomb``); without it, Coulomb and viscous only.",
    ("spec-link-friction", "stribeck_velocity"): "Stribeck velocity ``v_s``.",
    ("spec-link-friction", "exponent"): "Stribeck exponent ``δ``.",
    ("spec-link-friction", "viscous"): "Viscous coefficient ``B``.",
    ("spec-link-friction", "side"): "Acts on the joint's or on the motor's velocity (``motor`` needs a flexible "
                                    "transmission).",
    ("spec-link-friction", "regularization"): "``sgn(v) = tanh(v / regularization)``; 0 compiles the exact sign.",
    # controllers
    ("spec-controller", "coordinate"): 'The free joint coordinate it drives, e.g. ``"arm.q"``.',
    ("spec-controller", "law"): "PD, PID (integral states are extra integrator states) or computed torque "
                                "(the model's own inverse dynamics in the rigid limit).",
    ("spec-controller", "reference"): "The reference the coordinate tracks: a profile or a number.",
    ("spec-controller", "kp"): "Proportional gain.",
    ("spec-controller", "ki"): "Integral gain (``pid`` only).",
    ("spec-controller", "kd"): "Derivative gain.",
    ("spec-controller", "measure"): "Feed back the joint coordinate or the motor's (a flexible transmission).",
    # profiles
    ("spec-profile-constant", "value"): "The constant value.",
    ("spec-profile-cycloidal", "start"): "Value at ``t = 0``.",
    ("spec-profile-cycloidal", "travel"): "Change over the motion; held after ``duration`` (Yüksel & Gürgöze "
                                          "1997, eq. 28).",
    ("spec-profile-cycloidal", "duration"): "Duration of the motion, s.",
    ("spec-profile-quintic", "start"): "Value at ``t = 0``.",
    ("spec-profile-quintic", "travel"): "Change over the motion, rest to rest.",
    ("spec-profile-quintic", "duration"): "Duration of the motion, s.",
    ("spec-profile-sine", "amplitude"): "Amplitude.",
    ("spec-profile-sine", "frequency"): "Frequency, Hz.",
    ("spec-profile-sine", "phase"): "Phase, rad.",
    ("spec-profile-sine", "offset"): "Constant added.",
    ("spec-profile-table", "t"): "Times, s, increasing.",
    ("spec-profile-table", "values"): "Values at those times; interpolated by a cubic.",
}
