# Grasp sequences of thesis 2.7 for the UB Hand 3 in joint space (channels: the hand's
# independent joints [rad]; see ubhand_description/data/ub_hand3.yaml), about 6 s:
#   1. the thumb turns into opposition;
#   2. enveloping grasp of a bottle (Fig. 2.21a): all fingers close around it, hold;
#   3. release;
#   4. fingertip manipulation (Fig. 2.21b, 2.22): index and thumb pinch and roll a small
#      object between their tips, middle finger assisting.
initial: {index_yaw: 0.0, index_proximal: 0.0, index_medial: 0.0, index_distal: 0.0,
          middle_proximal: 0.0, middle_medial: 0.0, middle_distal: 0.0,
          ring_proximal: 0.0, ring_medial: 0.0,
          little_yaw: 0.0, little_proximal: 0.0, little_medial: 0.0,
          thumb_rotation: 0.0, thumb_flexion: 0.0, thumb_medial: 0.0}
segments:
  - duration: 0.3
  - duration: 0.6                                    # 1. thumb into opposition
    thumb_rotation: {shape: min_jerk, to: 0.35}
    thumb_flexion: {shape: min_jerk, to: 0.5}
  - duration: 1.0                                    # 2. enveloping grasp
    index_proximal: {shape: min_jerk, to: 0.9}
    index_medial: {shape: min_jerk, to: 0.9}
    index_distal: {shape: min_jerk, to: 0.6}
    middle_proximal: {shape: min_jerk, to: 0.9}
    middle_medial: {shape: min_jerk, to: 0.9}
    middle_distal: {shape: min_jerk, to: 0.6}
    ring_proximal: {shape: min_jerk, to: 0.9}
    ring_medial: {shape: min_jerk, to: 0.8}
    little_yaw: {shape: min_jerk, to: 0.1}
    little_proximal: {shape: min_jerk, to: 0.9}
    little_medial: {shape: min_jerk, to: 0.8}
    thumb_medial: {shape: min_jerk, to: 0.6}
  - duration: 1.0                                    #    hold the bottle
  - duration: 0.8                                    # 3. release
    index_proximal: {shape: min_jerk, to: 0.0}
    index_medial: {shape: min_jerk, to: 0.0}
    index_distal: {shape: min_jerk, to: 0.0}
    middle_proximal: {shape: min_jerk, to: 0.0}
    middle_medial: {shape: min_jerk, to: 0.0}
    middle_distal: {shape: min_jerk, to: 0.0}
    ring_proximal: {shape: min_jerk, to: 0.0}
    ring_medial: {shape: min_jerk, to: 0.0}
    little_yaw: {shape: min_jerk, to: 0.0}
    little_proximal: {shape: min_jerk, to: 0.0}
    little_medial: {shape: min_jerk, to: 0.0}
    thumb_medial: {shape: min_jerk, to: 0.0}
  - duration: 0.8                                    # 4. pinch
    index_yaw: {shape: min_jerk, to: 0.15}
    index_proximal: {shape: min_jerk, to: 0.6}
    index_medial: {shape: min_jerk, to: 0.5}
    index_distal: {shape: min_jerk, to: 0.3}
    middle_proximal: {shape: min_jerk, to: 0.5}
    middle_medial: {shape: min_jerk, to: 0.4}
    thumb_flexion: {shape: min_jerk, to: 0.7}
    thumb_medial: {shape: min_jerk, to: 0.4}
  - duration: 1.0                                    #    roll between the tips
    index_yaw: {shape: sine, amplitude: 0.1, frequency: 1.0}
    index_proximal: {shape: sine, amplitude: 0.1, frequency: 1.0}
    thumb_rotation: {shape: sine, amplitude: 0.1, frequency: 1.0}
  - duration: 0.5                                    #    open
    index_yaw: {shape: min_jerk, to: 0.0}
    index_proximal: {shape: min_jerk, to: 0.0}
    index_medial: {shape: min_jerk, to: 0.0}
    index_distal: {shape: min_jerk, to: 0.0}
    middle_proximal: {shape: min_jerk, to: 0.0}
    middle_medial: {shape: min_jerk, to: 0.0}
    thumb_rotation: {shape: min_jerk, to: 0.0}
    thumb_flexion: {shape: min_jerk, to: 0.0}
    thumb_medial: {shape: min_jerk, to: 0.0}
