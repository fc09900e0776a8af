# Defaults of the `play` node (exo_tools). Use: --ros-args --params-file $(find-pkg-share exo_tools)/params/play.yaml
player:
  ros__parameters:
    bag: ""                    # bag directory (required)
    rate: 1.0                  # playback speed factor
    clock: false               # publish /clock from bag time (the recorded /clock is then not replayed)
    clock_hz: 100.0            # /clock rate
    loop: false                # start again when done
    start_delay: 0.5           # s after creating the publishers, so that discovery completes first
    wait_for_subscribers: 0    # wait until every topic has this many subscribers (0: do not wait)
    wait_timeout: 10.0         # s, longest such wait
    qos_depth: 10              # publisher depth where the bag stores none (discovery does not carry it)
    skip_unknown_types: false  # false: a type that cannot be imported is an error (exit 3)
