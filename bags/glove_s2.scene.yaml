rate_hz: 30
pose_topic: /mocap/{body}/pose
hands: {}
objects: [cup, box]
joint_state_topic: /glove/joint_states
glove_body: hand
