; A 100 mm square printed with relative moves only, two layers of 10 mm.
G21
G90
G0 X0 Y0 Z10
G91
M83
G1 X100 E5 F1200 ; <first>
G1 Y100 E5
G1 X-100 E5
G1 Y-100 E5
G0 Z10
G1 X100 E5 ; <second>
G1 Y100 E5
G1 X-100 E5
G1 Y-100 E5
