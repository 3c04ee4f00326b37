; A 10 inch square, 0.5 inch above the floor.
G20 ; inches
G90
M82
G92 E0
G0 X0 Y0 Z0.5
G1 X10 E1 F600 ; <wall> 600 in/min = 0.254 m/s
G1 Y10 E2
G1 X0 E3
G1 Y0 E4
