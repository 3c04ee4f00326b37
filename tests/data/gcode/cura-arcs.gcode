;FLAVOR:Marlin
;TIME:600
;Filament used: 1.2m
;Layer height: 10
;MINX:150
;MINY:100
;MAXX:550
;MAXY:300
;Generated with Cura_SteamEngine 5.6.0
M140 S0
M104 S0
M109 S0
G28 ;Home
G92 E0
G1 Z15.0 F6000 ;Move the platform down 15mm
M82 ;absolute extrusion mode
G92 E0
;LAYER_COUNT:2
;LAYER:0
M106 S255
G0 F6000 X250 Y200 Z10
;TYPE:WALL-OUTER
G2 X250 Y200 I-50 J0 E3.14159 F3000 ; <circle> full circle, centre (200, 200), r 50
G1 F2400 E1.14159 ; retract
G0 X400 Y100 Z10.5 ; travel with a Z-hop
G0 Z10
G1 F2400 E3.14159 ; unretract
;TYPE:WALL-INNER
G1 F3000 X500 Y100 E4.14159 ; <rounded>
G3 X550 Y150 I0 J50 E4.92699
G1 X550 Y250 E5.92699
G3 X500 Y300 R50 E6.71239
G1 X400 Y300 E7.71239
G1 X400 Y100 E9.71239
G1 F2400 E7.71239
;LAYER:1
G0 X250 Y200 Z20.4
G0 Z20
G1 F2400 E9.71239
;TYPE:WALL-OUTER
G3 X250 Y200 I-50 J0 E12.85398 F3000 ; <circle 2> counter-clockwise
G1 F2400 E10.85398
G0 X400 Y100 Z20.5
G0 Z20
G92 E0
G1 F2400 E2
;TYPE:WALL-INNER
G1 F1500 X500 Y100 E3 ; <rounded 2> slower straight walls
G2 X550 Y50 R-50 E3.78540 F3000 ; the long way round, 270 degrees clockwise
G1 F2400 E1.78540
;TIME_ELAPSED:600.0
M140 S0
M107
G91 ;Relative positioning
G1 E-2 F2700 ;Retract a bit
G1 E-2 Z0.2 F2400 ;Retract and raise Z
G1 X5 Y5 F3000 ;Wipe out
G1 Z10 ;Raise Z more
G90 ;Absolute positioning
M84 X Y E ;Disable all steppers but Z
M82 ;absolute extrusion mode
M104 S0
;End of Gcode
