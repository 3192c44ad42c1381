# camera_node / urgr/CameraNodelet defaults. Every parameter is documented in docs/PARAMETERS.md.
rate: 30.0                   # Hz; 0 = the source's own rate (video files), 30 for folders
loop: false                  # files and folders: start again at the end
width: 640                   # resize (and for devices, request) this size; 0 with height 0 = native
height: 480
frame_id: camera_optical_frame
camera_name: camera
camera_info_url: ""          # e.g. file:///home/robot/.ros/camera_info/camera.yaml; "" = field-of-view model
hfov_deg: 65.0               # field of view assumed when no calibration is given
retry_period: 1.0            # s between reopen attempts when a live camera stops delivering
exit_at_end: true            # camera_node shuts down when a file/folder source ends (ends a demo)
wait_for_subscribers: 0      # hold the first frame until this many subscribers (offline runs)
