# How each catalogue servo's body (body_mm in actuators.yaml) sits on the rig, for the
# workspace's collision checks (rig.rig_bodies reads it).
#
# The catalogue gives a box size but not which side carries the shaft or where on that
# side it is. For each model: which of the three body_mm figures runs along the horn at
# servo angle 0 (horizontal, tangent to the base circle), which is vertical and which runs
# along the shaft, and how far the shaft's axis lies from the end of the body on the horn
# side. Each figure is {value, source}; "assumed: why" where no checked drawing gave it.

MG996R:
  along_horn: {value: 0, source: "assumed: the 40.7 mm length lies along the horn (the servo on its side, as on the paper rig's base plates)"}
  vertical: {value: 1, source: "assumed: the 19.7 mm width is vertical, centred on the shaft"}
  along_shaft: {value: 2, source: "TowerPro MG996R drawing: the 42.9 mm height runs along the output shaft"}
  shaft_from_end_mm: {value: 10.0, source: "assumed: a standard-size servo's shaft sits about 10 mm from one end (not checked on a drawing)"}
DS3218:
  along_horn: {value: 0, source: "assumed: as the MG996R (standard size)"}
  vertical: {value: 1, source: "assumed: as the MG996R (standard size)"}
  along_shaft: {value: 2, source: "assumed: as the MG996R (standard size)"}
  shaft_from_end_mm: {value: 10.0, source: "assumed: as the MG996R (standard size)"}
XM430-W350:
  along_horn: {value: 1, source: "assumed: the 46.5 mm height lies along the horn"}
  vertical: {value: 0, source: "assumed: the 28.5 mm width is vertical, centred on the shaft"}
  along_shaft: {value: 2, source: "assumed: the 34.0 mm depth runs along the shaft (horn on the large face)"}
  shaft_from_end_mm: {value: 14.25, source: "assumed: the horn centred in the square end of the body (half the 28.5 mm width)"}
XL430-W250:
  along_horn: {value: 1, source: "assumed: as the XM430-W350 (the same X430 case)"}
  vertical: {value: 0, source: "assumed: as the XM430-W350"}
  along_shaft: {value: 2, source: "assumed: as the XM430-W350"}
  shaft_from_end_mm: {value: 14.25, source: "assumed: as the XM430-W350"}
