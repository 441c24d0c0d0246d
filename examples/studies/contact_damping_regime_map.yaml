# The seed's contact-damping regime map (section 4.7.2, Fig. 4.32): time marching of the 4-DOF
# rotor/stator at Omega = 9 Hz with Hertzian contact (k_c = 1e10 N/m^1.5, mu = 0.5, h = 0.3 mm)
# for a grid of normal (c_n = c_c) and tangential (c_t) contact damping [s/m]; per cell the
# whirl direction of the rotor (sign of its dominant frequency) and whether the response still
# grows: 'stable forward whirl' (F), 'stable backward whirl' (S), 'unstable backward whirl' (U).
#   windmill study examples/studies/contact_damping_regime_map.yaml -o regime_map --workers 2
#   windmill plot regime_map --kind study --output regime -o regime_map.png
name: contact_damping_regime_map
model: seed_4_7_2_model.yaml
parameters:
  grid:
    elements[3].c_c: [1.0e-4, 1.0e-2, 1.0e-1]
    elements[3].c_t: [1.0e-4, 1.0e-2, 1.0e-1, 1.0]
analysis:
  time: {speed: 9 Hz, revolutions: 12, method: LSODA, atol: 1.0e-9, tail: 0.4}
extract: [max_amplitude, whirl, stability, subharmonic]
