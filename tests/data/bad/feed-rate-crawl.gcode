; A G-code whose feed rate (F0.0001 mm/min) would make the print months long.
G21
G90
M82
G1 Z0.01 F600
G1 X0 Y0
G1 X1000 Y0 E10 F0.0001
