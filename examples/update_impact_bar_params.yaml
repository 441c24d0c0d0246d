# PARAMS file of `windmill update` for the LADISK hammer test (shared/data/ladisk-beam-impact):
#
#   windmill update impact_bar --frf ../shared/data/ladisk-beam-impact/acceleration.lvm \
#       --params examples/update_impact_bar_params.yaml --fmin 300 --fmax 10000 --modes 5 -o out
#
# The bar's thickness (section height, the bending direction z) and E are identified; the
# measurement section says which model DOF each recorded signal is: the hammer force and the
# accelerometer both on node 1 along +z (the model's bending direction of the x-z plane). For
# a UFF/CSV file the same section (without `channel:`) replaces the file's own node/direction
# labels, e.g. a foreign file whose response is "+X" in its own axes: {node: 1, dof: uz}.
parameters:
  - {name: h, kind: section, key: height, select: {group: bar}, bounds: [2.0e-3, 40.0e-3]}
  - {name: E, kind: E, select: {material: steel}, bounds: [50.0e9, 400.0e9]}
measurement:
  input: {node: 1, dof: uz, channel: force}            # the record's "Force (Trigger)" [N]
  outputs:
    - {node: 1, dof: uz, channel: acceleration}        # "Acceleration (Trigger)" [g]
  hits: 1                 # one impact in the record
  force_window: true      # rectangular window around the pulse (default)
