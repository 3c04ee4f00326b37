( A concrete printer's file: no E words, the pump is switched with M3 and M5. )
( 400 mm square, two layers of 10 mm, 6000 mm/min. )
G17 G21 G90
G0 Z10
G0 X0 Y0
M3 S800 ( pump on )
G1 X400 Y0 F6000 ; <first>
G1 X400 Y400
G1 X0 Y400
G1 X0 Y0
M5 ( pump off )
G0 Z15
G0 X0 Y0
G0 Z20
M3 S800
G1 X400 Y0 ; <second>
G1 X400 Y400
G1 X0 Y400
G1 X0 Y0
M5
G0 Z100
M30
