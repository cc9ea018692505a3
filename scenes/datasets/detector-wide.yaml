# Session-4 training data for the proposed tracker's detector: the settings of
# detector-native.yaml (256x136, draft quality, 10-40 px airframes, distractors off, absent
# frames as negatives) with many short sequences instead of few long ones. A model trained on
# detector-native's 20 training sequences (200 frames) reached val mAP@0.5 0.19 but test 0.003
# (runs/det3, docs/proposed.md): ten frames of one sequence are nearly one scene, so what the
# detector lacks is scenes, not frames. Here 3-frame sequences give 30 scenes per background.
name: detector-wide
seed: 5151
backgrounds:
  building: {frames: {train: 90, val: 12, test: 12}, sequence_frames: 3}
  tile: {frames: {train: 90, val: 12, test: 12}, sequence_frames: 3}
  glass: {frames: {train: 90, val: 12, test: 12}, sequence_frames: 3}
  sky: {frames: {train: 90, val: 12, test: 12}, sequence_frames: 3}
  wood: {frames: {train: 90, val: 12, test: 12}, sequence_frames: 3}
camera:
  width: 256
  height: 136
  focal_length_mm: [24, 48]
  quality: draft
  target_px: [10, 40]
events: {distractor: 0}
outputs: {raw: false, clean: false, mask: true}
