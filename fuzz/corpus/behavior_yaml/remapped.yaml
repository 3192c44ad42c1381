rate_hz: 100
recognition: {agreement_k: 2, agreement_n: 3, require_onset: true}
gestures:
  thumbs_up: {behavior: side_step, speed_mps: 0.5}
  pointing: {behavior: keep}
