# The seed's contact-damping regime map (section 4.7.2, Fig. 4.32): time marching of the 4-DOF
# rotor/stator at Omega = 9 Hz with Hertzian contact (k_c = 1e10 N/m^1.5, mu = 0.5, h = 0.3 mm)
# for a grid of normal (c_n = c_c) and tangential (c_t) contact damping [s/m]; per cell the
# whirl direction of the rotor (sign of its dominant frequency) and whether the response still
# grows: 'stable forward whirl' (F), 'stable backward whirl' (S), 'unstable backward whirl' (U).
#   windmill study examples/studies/contact_damping_regime_map.yaml -o regime_map --workers 2
#   windmill plot regime_map --kind study --output regime -o regime_map.png
#
# Measured (this 3 x 4 grid, 12 revolutions per cell; 12 cases in 733 s wall on 2 loaded cores):
#   c_t = 1e-4 : c_n = 1e-2, 1e-1 -> U (blow-up within the first revolution);
#                c_n = 1e-4       -> a bounded forward whirl of 76 mm (250 h) at 681 rad/s
#                                    (a run-away the detector calls "stable forward")
#   c_t = 1e-2 : F (forward whirl at 458 rad/s, 2.1 mm = 7 h)   for every c_n
#   c_t = 1e-1 : S (stable backward whirl at -270 rad/s, 0.52 mm) for every c_n
#   c_t = 1    : F (forward whirl, 0.24-0.30 mm)                  for every c_n
# Against the seed's statements of 4.7.2: low c_t unstable, then stable backward whirl with
# increasing c_t, then forward whirl when the tangential damping force outgrows friction —
# reproduced along c_t (except the c_n = 1e-4 corner, bounded there). The forward whirl at
# c_t = 1e-2 sits where the seed has its "creeping instability" band with the forward-whirl
# examples (c), (f). NOT reproduced: "c_n >= 1e-2 always forward whirl" — here c_n changes
# nothing at c_t >= 1e-2 and does not stabilise c_t = 1e-4. Possible reasons: the reading of
# omega_s and zeta (above), the seed's velocity safeguard (4.7) against this element's,
# 12 revolutions (too short for slow growth).
name: contact_damping_regime_map
model: seed_4_7_2_model.yaml
parameters:
  grid:
    elements[3].c_c: [1.0e-4, 1.0e-2, 1.0e-1]
    elements[3].c_t: [1.0e-4, 1.0e-2, 1.0e-1, 1.0]
analysis:
  time: {speed: 9 Hz, revolutions: 12, method: LSODA, atol: 1.0e-9, tail: 0.4}
extract: [max_amplitude, whirl, stability, subharmonic]
