# The bottle mouth on the motion-capture rigid body (mouth_publisher ~offset).
# This one is the simulated lab's (config/lab.yaml body_to_mouth); measure your own with
#   rosrun tams_pour calibrate mouth --out mouth.yaml
frame_id: bottle_body
child_frame_id: bottle_mouth
translation: [0.01200, -0.00800, 0.14200]
rotation: [0.023535, -0.008417, 0.295714, 0.954949]
