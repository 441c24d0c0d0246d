# 3 x 3 grid (friction x clearance) on the seed's 4-DOF model (Table 4.1) with HBM continuation
# over speed: max amplitudes, contact speed range, folds, first unstable speed per case.
#   windmill study examples/studies/friction_gap_4dof.yaml -o friction_gap --workers 2
name: friction_gap_4dof
model: jeffcott_4dof
parameters:
  grid:
    elements[3].mu: [0.05, 0.1, 0.2]
    elements[3].clearance: [1.5, 2.0, 2.5]
analysis:
  continuation: {method: hbm, harmonics: 3, from: 0.5, to: 2.0}
extract: [max_amplitude, contact_range, folds, first_unstable_speed]
