# The TAMS UR5 pouring cell: every frame and dimension, in metres, radians, kilograms.
# Read by the URDF generator (rosrun tams_pour cell_urdf) and by the code (tams_pour.cell.config);
# nothing here is repeated elsewhere.
#
# Origins are {xyz: [x, y, z], rpy: [roll, pitch, yaw]} of a child frame in its parent frame.
# Shapes: box size [x, y, z]; cylinder size [radius, length] along the local z; sphere [radius].

world_frame: world

table:
  frame: table_top
  origin: {xyz: [0.0, 0.0, 0.78], rpy: [0, 0, 0]}   # table_top in world
  size: [0.80, 1.00]                                   # x, y of the top plate
  thickness: 0.03
  leg_size: 0.05
  color: [0.72, 0.55, 0.36, 1.0]

# Fixed objects standing on the table, origins in table_top.
table_tag:          # AprilTag 36h11 the camera locates the table with
  frame: table_tag
  origin: {xyz: [0.25, -0.38, 0.0], rpy: [0, 0, 0]}
  size: 0.20
  family: tag36h11
  id: 0

scale:              # USB scale the bottle stands on between pours; frame on its weighing plate
  frame: scale
  origin: {xyz: [-0.22, -0.30, 0.035], rpy: [0, 0, 0]}
  size: [0.16, 0.16, 0.035]
  color: [0.15, 0.15, 0.15, 1.0]

glass:              # frame at the inside bottom centre of the glass, z up (thesis 5.2, 5.4)
  frame: glass
  # on an upside-down cup as in the recordings (thesis 5.2), so the human pour heights fit
  origin: {xyz: [0.0, -0.10, 0.093], rpy: [0, 0, 0]}
  stand_height: 0.085
  stand_radius: 0.04
  # its type in config/glasses.yaml (radii, height, bottom, empty mass; keys given here win)
  type: tumbler_390
  # Pour markers 1-3 (thesis table 5.1): liquid heights above the glass frame, ~55, 80, 110 g
  markers: [0.015, 0.022, 0.030]
  color: [0.75, 0.88, 1.0, 0.45]

camera:             # RGB-D camera on a tripod, looking at the table
  frame: camera_link
  optical_frame: camera_color_optical_frame
  origin: {xyz: [0.75, -0.95, 1.45], rpy: [0, 0.62, 2.3]}   # in world
  size: [0.03, 0.17, 0.03]
  tripod_height: 1.42
  # its colour image (a RealSense D435's 640 x 480 mode, no distortion)
  intrinsics: {width: 640, height: 480, fx: 615.0, fy: 615.0, cx: 320.0, cy: 240.0}
  color: [0.1, 0.1, 0.1, 1.0]

ur5:
  prefix: ur5_
  parent: table_top
  # The arm stands on a mounting pedestal at the back of the table, turned so that the
  # bartender's pour_default pose holds the bottle upright beside the glass.
  mount_plate: {size: [0.16, 0.16, 0.40], color: [0.6, 0.6, 0.62, 1.0]}
  origin: {xyz: [0.0, 0.42, 0.40], rpy: [0, 0, 1.978]}   # ur5_base_link in table_top
  # Official DH parameters (ur_kinematics UR5_PARAMS), alpha = [pi/2, 0, 0, pi/2, -pi/2, 0].
  dh: {d1: 0.089159, a2: -0.42500, a3: -0.39225, d4: 0.10915, d5: 0.09465, d6: 0.0823}
  # Offsets of the URDF link frames along the joint axes (ur_description); they sum with the
  # wrist_1 offset to d4 and do not change the kinematics.
  shoulder_offset: 0.13585
  elbow_offset: -0.1197
  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint,
           wrist_3_joint]
  limits:
    position: [6.283185307179586, 6.283185307179586, 3.141592653589793,
               6.283185307179586, 6.283185307179586, 6.283185307179586]   # +- rad
    velocity: [3.141592653589793, 3.141592653589793, 3.141592653589793,
               3.141592653589793, 3.141592653589793, 3.141592653589793]   # rad/s
    # Not published by Universal Robots; 3.0 rad/s^2 is this cell's default (the thesis text
    # states no value).
    acceleration: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0]                         # rad/s^2
    jerk: [40.0, 40.0, 40.0, 40.0, 40.0, 40.0]                            # rad/s^3
    effort: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]                       # N m
  named_states:
    pour_default: [0.0, -2.3562, -2.3562, 1.5708, 0.0, 0.0]   # tams_ur5_bartender
  color: [0.55, 0.65, 0.78, 1.0]
  joint_color: [0.25, 0.28, 0.32, 1.0]
  radii: {shoulder: 0.060, upper_arm: 0.054, forearm: 0.040, wrist: 0.045}

# Tool chain on the flange: FT150 sensor, wireless adapter, Robotiq 3-finger gripper.
ft150:
  frame: ft150_link
  parent: ur5_ee_link
  origin: {xyz: [0, 0, 0], rpy: [0, 1.5707963267948966, 0]}   # z out of the flange
  radius: 0.0375
  length: 0.0375
  color: [0.2, 0.2, 0.22, 1.0]

wireless:
  frame: wireless_link
  radius: 0.040
  length: 0.030
  color: [0.05, 0.3, 0.6, 1.0]

gripper:
  palm_frame: s_model_palm
  tool_frame: s_model_tool0
  palm_size: [0.14, 0.12, 0.09]          # z along the approach direction
  # s_model_tool0 in the palm frame: between the finger tips; x along the approach direction,
  # z along the axis of a grasped bottle (upright bottle <=> s_model_tool0 level with table_top).
  tool_origin: {xyz: [0, 0, 0.145], rpy: [0, -1.5707963267948966, 0]}
  finger:
    joints: [s_model_finger_1_joint, s_model_finger_2_joint, s_model_finger_middle_joint]
    # Fingers 1 and 2 face the middle finger across the palm y axis, at right angles to the
    # axis of a grasped bottle (palm -x); each closes by turning about the palm x axis.
    base_xyz: [[0.036, 0.045, 0.045], [-0.036, 0.045, 0.045], [0.0, -0.045, 0.045]]
    closing_direction: [1, 1, -1]        # sign of the rotation about palm x that closes it
    open: 0.05                           # rad
    closed: 0.60                         # rad, fully closed without an object
    link_size: [0.022, 0.025, 0.10]
    effort: 10.0
    velocity: 1.2
  color: [0.25, 0.25, 0.27, 1.0]
  finger_color: [0.4, 0.4, 0.42, 1.0]

# The bottle the cell pours from, by name in config/bottles.yaml, and what it holds.
bottle:
  type: water_075
  liquid: water                                       # by name in config/liquids.yaml
  frame: bottle
  home_frame: scale                                   # stands upright on the scale when free
  grasp_tolerance: 0.03                               # m, gripper to grasp point for a grasp

# The bottle rack (thesis 6.1: the bartender takes a bottle from the table and puts it back):
# slots at known places on the table, each the database entry of the bottle standing in it
# (its type in config/bottles.yaml and its liquid in config/liquids.yaml); slot frames are
# <frame>_<name>, at the bottom centre of the bottle, z up.
rack:
  frame: rack
  origin: {xyz: [0.0, 0.0, 0.0], rpy: [0, 0, 0]}     # in table_top
  slots:
  # behind the pour_default pose, on the side the arm does not sweep when pouring (on the
  # other side, 17 of 20 demo pours chose another rotation with bottles standing there)
    - {name: front, xy: [-0.32, 0.12], bottle: water_075, liquid: water}
    - {name: back, xy: [-0.32, 0.30], bottle: water_075, liquid: simple_syrup}
