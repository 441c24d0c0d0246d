# The seed's contact-damping regime map (section 4.7.2, Fig. 4.32): time marching of the 4-DOF
# rotor/stator at Omega = 9 Hz with Hertzian contact (k_c = 1e10 N/m^1.5, mu = 0.5, h = 0.3 mm)
# for a grid of normal (c_n = c_c) and tangential (c_t) contact damping [s/m]; per cell the
# whirl direction of the rotor (sign of its dominant frequency) and whether the response still
# grows: 'stable forward whirl' (F), 'stable backward whirl' (S), 'unstable backward whirl' (U).
#   windmill study examples/studies/contact_damping_regime_map.yaml -o regime_map --workers 2
#   windmill plot regime_map --kind study --output regime -o regime_map.png
#
# Units. The seed gives c_n, c_t without a usable unit ("[sN/m]") and argues (4.7.2) that its
# threshold c_n ~ 1e-2 "coincides with a coefficient of restitution eps ~ 0" at impact speeds
# of ~100 mm/s by its equation (2.4), eps = 1 - c_c * delta'. That holds only with delta' in
# mm/s: 1 - 1e-2 * 100 = 0; in SI, 1 - 1e-2 * 0.1 = 0.999 (a nearly elastic impact), and eps = 0
# needs c_c = 1 / 0.1 m/s = 10 s/m. The seed's damping values are therefore read as s/mm, i.e.
# 1e3 x the same number in s/m (this element's unit). The grid spans both readings of c_n:
# 1e-4, 1e-2, 1e-1 s/m (the seed's numbers taken as SI) and 10, 100 s/m (its 1e-2, 1e-1 s/mm).
#
# Measured (12 revolutions per cell, LSODA atol 1e-9; cells with c_c <= 0.1 s/m from the first
# 3 x 4 run: 733 s wall for 12 cases on 2 loaded cores; c_c = 10, 100 s/m: 78 s for 8 cases):
#   c_c [s/m] | c_t = 1e-4  1e-2  1e-1  1   [s/m]
#   1e-4      |       F*    F     S     F     (* a bounded run-away forward whirl, 76 mm = 250 h)
#   1e-2      |       U     F     S     F
#   1e-1      |       U     F     S     F
#   10        |       U     U     U     F     (backward whirl at -345 / -329 rad/s, growing)
#   100       |       F     F     F     F     (synchronous forward whirl, 58.75 rad/s, 0.45 mm)
#   (spot checks at c_t = 1e-4: c_c = 30 and 50 s/m are F as well: the threshold lies between
#   10 and 30 s/m, i.e. 1-3 x the eps = 0 value of eq. (2.4) at 100 mm/s.)
# Against the seed's statements of 4.7.2:
#   * "for c_n around 1e-2 and larger the system always responds in forward whirl": reproduced
#     with c_n in s/mm (c_c >= 30 s/m: forward whirl for every c_t); NOT with the same numbers
#     in s/m (c_c = 1e-2, 1e-1 s/m change nothing at c_t >= 1e-2 and do not stabilise 1e-4).
#   * below it, the regime "depends entirely on c_t": low c_t unstable backward whirl, then a
#     stable backward whirl, then forward whirl once the tangential damping force outgrows
#     friction: reproduced along c_t for c_c <= 0.1 s/m (U -> S -> F), except the c_c = 1e-4
#     corner (bounded there). The forward whirl at c_t = 1e-2 sits where the seed has its
#     "creeping instability" band with the forward-whirl examples (c), (f). Along c_t the
#     seed's numbers match as SI values, not as s/mm — the seed's c_t axis (its figure is not
#     in the text) cannot be checked further; the ring element's tangential damping is seed
#     eq. (4.4) with its safeguard (4.7), whose "otherwise" branch (1.5 c_t delta'_n) is read
#     as 1.5 c_n delta'_n.
name: contact_damping_regime_map
model: seed_4_7_2_model.yaml
parameters:
  grid:
    elements[3].c_c: [1.0e-4, 1.0e-2, 1.0e-1, 10.0, 100.0]
    elements[3].c_t: [1.0e-4, 1.0e-2, 1.0e-1, 1.0]
analysis:
  time: {speed: 9 Hz, revolutions: 12, method: LSODA, atol: 1.0e-9, tail: 0.4}
extract: [max_amplitude, whirl, stability, subharmonic]
