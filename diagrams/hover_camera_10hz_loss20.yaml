# Hover at 1.5 m under I-SSMPC on estimated states, with a 10 Hz load camera and a lossy
# MultiWii-like link in both directions: 20 % of the packets lost in bursts (Gilbert–Elliott,
# mean burst 2 packets), 1–2 ms delay, 3 ms timeout with last-value hold (Section 6.3).
# The load starts 0.1 rad off the vertical, so the estimator has a swing to follow between frames.
# Run: tiltrotor run diagrams/hover_camera_10hz_loss20.yaml --out out/hover_camera_10hz_loss20
name: hover_camera_10hz_loss20
description: hover, estimated states, 10 Hz camera, 20 % bursty packet loss (I-SSMPC)
duration: 15.0
controller: {kind: i_ssmpc, qp_solver: daqp}
trajectory:
  hover: {position: [0.0, 0.0, 1.5], yaw: 0.0}
initial: {position: [0.0, 0.0, 1.5], at_equilibrium: true, load_offset: [0.1, 0.0]}
sensors:
  enabled: true
  camera: {rate_hz: 10.0}
link:
  enabled: true
  directions: both
  loss_probability: 0.2
  loss_model: gilbert_elliott
  burst_length: 2.0
  latency: 0.001
  jitter: 0.001
  timeout: 0.003
