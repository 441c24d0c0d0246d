# Contact speed range of the seed's rig (set-up A) over stator mass x stator stiffness (seed
# chapter 4's stator studies): HBM continuation over 10-30 Hz per case; the summary holds the
# speed range in contact (contact_from / contact_to [rad/s]), folds (jump speeds), the first
# unstable speed and the max amplitudes. ky and kz vary together (a zip block), crossed with
# the masses (blocks combine as a product). The contact law is the smooth (softplus-regularized)
# linear law and 5 harmonics: with the plain linear law and 3 harmonics the corrector of the
# first case stalls near 113 rad/s (step below ds_min).
#   windmill study examples/studies/rig_stator_mass_stiffness.yaml -o rig_stator --workers 2
#   windmill plot rig_stator --kind study --output contact_to -o rig_contact_to.png
name: rig_stator_mass_stiffness
model: rig_setup_A
set: ["elements[6].law=smooth_linear"]
parameters:
  grid:
    elements[5].mass: [3.3, 6.6, 13.2]
  zip:
    elements[5].ky: [0.75e5, 1.5008e5, 3.0e5]
    elements[5].kz: [0.75e5, 1.5008e5, 3.0e5]
analysis:
  continuation: {method: hbm, harmonics: 5, from: 10 Hz, to: 30 Hz}
extract: [max_amplitude, contact_range, folds, first_unstable_speed]
