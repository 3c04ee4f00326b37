<?xml version="1.0"?>
<!--
  Clearpath Ridgeback (R100) + Denso VS-087 + fixed concrete nozzle, for pwm-plan.

  Written for this project from docs/robot-facts.md (sourced numbers, copied from the reference notes) (sourced numbers);
  no upstream file was copied. One kinematic tree, root `world`, tip `nozzle_tip`:

    world -base_x(prismatic X)-> base_x_link -base_y(prismatic Y)-> base_y_link
          -base_theta(revolute Z)-> base_link -mid_mount(fixed)-> arm_mount
          -arm_base(fixed)-> arm_base_link -joint_1..joint_6-> J1..J6 (J6 frame = flange)
          -nozzle_joint(fixed)-> nozzle -nozzle_tip_joint(fixed)-> nozzle_tip

  Units SI (m, rad, s). Masses/inertias are placeholders: there is no dynamics data for
  either robot in the sourced material (FACTS §2, §5); pwm-plan only uses kinematics.
  Collision shapes: each link has two. <collision name="mesh"> is the real mesh (meshes/: the
  upstream DENSO COLLADA files and Clearpath's chassis collision STL, unchanged, licences in
  meshes/LICENSE-*), which pwm-plan checks as convex pieces that contain it and stay within
  the tolerance its pieces file states, 2 mm asked (meshes/*.pieces.obj, docs/collision.md).
  <collision name="box"> is a box that bounds the mesh, used only with `shapes = "boxes"` in
  the robot file's [collision] table (for speed comparisons). A generic URDF tool sees both, which together still bound the link.
  Adjacent links (base_link/arm_base_link, Jn/Jn+1, J6/nozzle) touch or overlap by design:
  the collision stage must skip adjacent pairs.
-->
<robot name="ridgeback_vs087">

  <!-- ============================ planar base ============================ -->
  <link name="world"/>
  <link name="base_x_link"/>
  <link name="base_y_link"/>

  <!-- Base joints are a planar (x, y, theta) model of the holonomic Ridgeback.
       Position limits are deliberately wide (+-1000 m, +-1000 rad): the floor is not
       bounded by the robot, and theta accumulates over closed-contour laps (each lap adds
       2 pi), so it must not be wrapped or clipped.
       Velocity limits: Ridgeback ROS 1 control.yaml gives 1.1 m/s linear and 2.0 rad/s
       angular; ROS 2 (clearpath_r100_ros2) gives 1.3 m/s and 4.0 rad/s. We take the more
       conservative ROS 1 values (1.1 m/s also matches the user manual "Speed, Maximum").
       Note: the real limit applies to vx, vy in the BASE frame; these URDF joints move along
       WORLD X and Y, so pwm-plan checks the base-frame limits from ridgeback_vs087.toml and
       these per-world-axis values are only for generic URDF tools. -->
  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="1.1"/>
  </joint>

  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="1.1"/>
  </joint>

  <!-- origin z = 0.0259: Ridgeback base_link height above the floor
       (wheel_radius 0.0759 - axle_offset 0.050, FACTS §3, derived from ridgeback.urdf.xacro). -->
  <joint name="base_theta" type="revolute">
    <parent link="base_y_link"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.0259" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="2.0"/>
  </joint>

  <!-- Chassis bounding box: 0.960 x 0.793 footprint (FACTS §3, urdf.xacro and user manual),
       from the 18 mm ground clearance to the 311 mm overall height (user manual, units
       >= R100-0111; older units are 296 mm, so 311 is the conservative bound).
       Relative to base_link (0.0259 above the floor): z from 0.018-0.0259 = -0.0079 to
       0.311-0.0259 = 0.2851, so height 0.2930 and centre z 0.1386.
       Wheels (radius 0.0759) stick out below the box, but they sit inside the footprint and
       only touch the floor, so they are left out. -->
  <link name="base_link">
    <collision name="mesh">
      <!-- Clearpath's collision mesh of the chassis (ridgeback_description body-collision.stl), in base_link's frame as upstream places it (chassis_link, fixed at the origin) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ridgeback_body-collision.stl"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="0 0 0.1386" rpy="0 0 0"/>
      <geometry><box size="0.960 0.793 0.2930"/></geometry>
    </collision>
  </link>

  <!-- Top-plate mount frame: height from Ridgeback ROS 1 `mid_mount` (ROS 2
       `default_mount`), z = 0.280 above base_link (FACTS §3: riser bottom 0.220 + riser
       0.055 + 0.005 plate). The arm sits at the FRONT of the plate, x = +0.25, y = 0: that
       is where Clearpath's integration guide puts the arm mounting holes (FACTS §3; the
       exact hole position is not in the sources, 0.25 m is our estimate: 0.23 m short of
       the 0.48 m half-length, room for the arm's base). It also matters for printing: at a
       concave corner the base must stop short of the wall ahead, and an arm at the front is
       then 0.25 m closer to the corner it has to print (measured: the centre mount cannot
       reach an L-shaped wall's inner corner within J2's limit). The planner keeps the
       arm's J1 axis, not the base centre, abeam of the nozzle. -->
  <link name="arm_mount"/>
  <joint name="mid_mount" type="fixed">
    <parent link="base_link"/>
    <child link="arm_mount"/>
    <origin xyz="0.25 0 0.280" rpy="0 0 0"/>
  </joint>

  <!-- ============================ Denso VS-087 ============================ -->
  <!-- Origins and axes: FACTS §1 (identical in every saved VS-087 URDF); all rpy = 0.
       The arm's own `base_link` is renamed `arm_base_link`. It is bolted to the mount with
       no offset or rotation (x forward on both). -->
  <joint name="arm_base" type="fixed">
    <parent link="arm_mount"/>
    <child link="arm_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Collision boxes below: axis-aligned boxes in each link frame that bound the vertices of
       the DENSO COLLADA meshes (denso_vs087/meshes/*.dae; their vertex coordinates are
       already in the URDF link frame, z up, despite <up_axis>Y_UP), rounded outward to 5 mm.
       Mesh vertex bounds (m), x / y / z:
         base_link  -0.2005..0.110 / -0.110..0.110  / 0..0.1985
         J1         -0.1113..0.1116 / -0.1174..0.1176 / -0.0285..0.2799
         J2         -0.0915..0.085 / -0.1035..0.1035 / -0.085..0.5162
         J3         -0.0751..0.075 / -0.0585..0.090  / -0.0751..0.2865
         J4         -0.0599..0.058 / -0.0539..0.0589 / -0.0285..0.1906
         J5         -0.0457..0.0458 / -0.0325..0.0455 / -0.050..0.0725
         J6 (flange disc) r 0.020, z -0.020..0 -->
  <link name="arm_base_link">
    <!-- x -0.205..0.110, y -0.110..0.110, z 0..0.200 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/base_link.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="-0.0475 0 0.100" rpy="0 0 0"/>
      <geometry><box size="0.315 0.220 0.200"/></geometry>
    </collision>
  </link>

  <!-- Position limits: hardware range (FACTS §2 column O/M), not the lab's task limits (L).
       Velocity limits: no source is authoritative (FACTS §2), so each joint takes the MIN of
       set A (vs087.urdf / vs087_original.urdf, 2018) and set B (vs087_pr57_107b78d.urdf, 2022).
       The PR57 macro values look inflated x2 and are not used. Effort is a placeholder (1 in
       every source). -->

  <!-- J1: +-170 deg. Velocity min(A 3.14159, B 3.92699) = 3.14159 (A). -->
  <joint name="joint_1" type="revolute">
    <parent link="arm_base_link"/>
    <child link="J1"/>
    <origin xyz="0 0 0.1975" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="1" velocity="3.14159"/>
  </joint>
  <link name="J1">
    <!-- x -0.115..0.115, y -0.120..0.120, z -0.030..0.280 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J1.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><box size="0.230 0.240 0.310"/></geometry>
    </collision>
  </link>

  <!-- J2: -100 .. +135 deg. Velocity min(A 2.87979, B 2.61799) = 2.61799 (B). -->
  <joint name="joint_2" type="revolute">
    <parent link="J1"/>
    <child link="J2"/>
    <origin xyz="0.030 0 0.1975" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.745329" upper="2.356194" effort="1" velocity="2.61799"/>
  </joint>
  <link name="J2">
    <!-- x -0.095..0.085, y -0.105..0.105, z -0.085..0.520 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J2.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="-0.005 0 0.2175" rpy="0 0 0"/>
      <geometry><box size="0.180 0.210 0.605"/></geometry>
    </collision>
  </link>

  <!-- J3: the narrower vs087.urdf range -133 .. +150 deg (column M: 3 deg margin per side
       inside the converter's -136 .. +153), taken as the conservative choice.
       Velocity min(A 3.45575, B 2.85833) = 2.85833 (B). -->
  <joint name="joint_3" type="revolute">
    <parent link="J2"/>
    <child link="J3"/>
    <origin xyz="0 0 0.445" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.32129" upper="2.61799" effort="1" velocity="2.85833"/>
  </joint>
  <link name="J3">
    <!-- x -0.080..0.075, y -0.060..0.090, z -0.080..0.290 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J3.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="-0.0025 0.015 0.105" rpy="0 0 0"/>
      <geometry><box size="0.155 0.150 0.370"/></geometry>
    </collision>
  </link>

  <!-- J4: +-270 deg. Velocity min(A 4.31969, B 3.92699) = 3.92699 (B). -->
  <joint name="joint_4" type="revolute">
    <parent link="J3"/>
    <child link="J4"/>
    <origin xyz="-0.020 0 0.287" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.712389" upper="4.712389" effort="1" velocity="3.92699"/>
  </joint>
  <link name="J4">
    <!-- x -0.060..0.060, y -0.055..0.060, z -0.030..0.195 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J4.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="0 0.0025 0.0825" rpy="0 0 0"/>
      <geometry><box size="0.120 0.115 0.225"/></geometry>
    </collision>
  </link>

  <!-- J5: +-120 deg. Velocity min(A 4.31969, B 3.02169) = 3.02169 (B). -->
  <joint name="joint_5" type="revolute">
    <parent link="J4"/>
    <child link="J5"/>
    <origin xyz="0 0 0.143" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="1" velocity="3.02169"/>
  </joint>
  <link name="J5">
    <!-- x -0.050..0.050, y -0.035..0.050, z -0.050..0.075 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J5.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="0 0.0075 0.0125" rpy="0 0 0"/>
      <geometry><box size="0.100 0.085 0.125"/></geometry>
    </collision>
  </link>

  <!-- J6: +-360 deg. Velocity min(A 6.91150, B 6.28319) = 6.28319 (B).
       The J6 frame origin is the flange face (the upstream URDFs have no tool0; the PR57
       tool0 transform looks wrong and is not reused, FACTS §1). -->
  <joint name="joint_6" type="revolute">
    <parent link="J5"/>
    <child link="J6"/>
    <origin xyz="0 0 0.080" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="1" velocity="6.28319"/>
  </joint>
  <link name="J6">
    <!-- flange disc: r 0.020, z -0.020..0 -->
    <collision name="mesh">
      <!-- DENSO's mesh of the link, in the link frame as the upstream URDF places it (origin 0, rpy 0) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/J6.dae"/></geometry>
    </collision>
    <collision name="box">
      <origin xyz="0 0 -0.010" rpy="0 0 0"/>
      <geometry><cylinder radius="0.020" length="0.020"/></geometry>
    </collision>
  </link>

  <!-- ============================ nozzle ============================ -->
  <!-- A straight nozzle on the flange axis, L = 0.25 m from the flange face to the tip.
       Why 0.25: it keeps the wrist (J5/J6, about 0.33 m above the tip with the 0.080 flange
       offset) well above the freshly printed wall, so the wrist never dips into the bead of
       the last layers. With the tip 0.05 m above the floor the wrist centre is then at
       about 0.38 m, 0.32 m below the J2 axis (0.70 m above the floor): at 0.55 m to the side
       the shoulder-to-wrist distance is about 0.61 m of the 0.875 m maximum, so the elbow
       stays well bent (far from the stretched-elbow singularity) instead of reaching down.
       Radius 0.02: the 1 cm nozzle plus the hose fitting, rounded up. -->
  <joint name="nozzle_joint" type="fixed">
    <parent link="J6"/>
    <child link="nozzle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="nozzle">
    <collision>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.020" length="0.250"/></geometry>
    </collision>
  </link>

  <!-- The tip frame: origin at the nozzle exit, z axis = nozzle axis pointing out of the
       nozzle (= flange z). Printing keeps this z axis along world -Z. -->
  <joint name="nozzle_tip_joint" type="fixed">
    <parent link="nozzle"/>
    <child link="nozzle_tip"/>
    <origin xyz="0 0 0.250" rpy="0 0 0"/>
  </joint>
  <link name="nozzle_tip"/>
</robot>
