rate_hz: 120
pose_topic: /mocap/{body}/pose
hands:
  right_hand: [right_thumb, right_index, right_middle]
  left_hand: [left_thumb, left_index, left_middle]
objects: [base_plate, handle, long_side_1, cap]
