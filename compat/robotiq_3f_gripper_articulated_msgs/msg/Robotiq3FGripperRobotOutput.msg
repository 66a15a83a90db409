# The 3-finger gripper's output registers (what the robot asks of the gripper), one byte
# each, as robotiq_3f_gripper_control writes them over Modbus. Activation, grasping mode
# (0 basic, 1 pinch, 2 wide, 3 scissor), go-to, automatic release, glove mode, individual
# control of the fingers and of the scissor axis; then position (0 open .. 255 closed),
# speed and force for finger A (all fingers unless rICF), B, C and the scissor axis.
uint8 rACT
uint8 rMOD
uint8 rGTO
uint8 rATR
uint8 rGLV
uint8 rICF
uint8 rICS
uint8 rPRA
uint8 rSPA
uint8 rFRA
uint8 rPRB
uint8 rSPB
uint8 rFRB
uint8 rPRC
uint8 rSPC
uint8 rFRC
uint8 rPRS
uint8 rSPS
uint8 rFRS
