# urgr_node parameters for every camera frame on 2 cores, loaded over config/recognizer.yaml:
#   roslaunch urgr urgr.launch recognizer_params:=$(rospack find urgr)/config/recognizer_realtime.yaml
# The person search runs on its own thread, at a lower priority, offered a frame every 10th while
# the pose follows the user; the hand stage reads its locators without their mirror image. What it
# buys and costs (docs/BENCHMARKS.md): urgr_bench 30 frames/s with a latency p95 of ~65 ms where the
# default answers ~25 with ~130 ms (the live graph as nodelets: 28 gestures/s, p95 ~70-100 ms, against
# 22, p95 ~150 ms); within a point of searching every frame on a clip whose
# arms rise over 0.4 s; 2.1 points fewer of the synthetic test split's single frames (no mirror read);
# its results depend on the machine's speed and load (the default's do not).
async_search: true
detect_every: 10
async_search_nice: 5
hand_mirror_read: "off"
threads: 1                   # the nets, the pose and the search each run on their own thread
