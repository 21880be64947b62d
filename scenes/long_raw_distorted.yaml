# The nominal long side through the ZED-like calibrated HD1080 rig, written as raw images with the
# lens distortion and the cameras' rotation (not rectified): the localizer must rectify them first
# (the camera's own output; `pallet render --video` records it as a ZED would deliver it).
base: long_zed_rig.yaml
name: long_raw_distorted
camera: {raw_distorted: true}
