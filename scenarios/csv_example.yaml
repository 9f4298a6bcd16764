# Voltages from a table (csv_example_input.csv, columns t,v1,v2), held from each
# row's time to the next (zero-order hold).  Relative paths are resolved against
# this file's folder.
description: CSV-driven input, a square path
duration: 3.0
solver: exact
parameters:
  x_min: -0.2
  x_max: 0.2
  y_min: -0.2
  y_max: 0.2
initial: {x: 0.0, y: 0.0}
input:
  csv: csv_example_input.csv
