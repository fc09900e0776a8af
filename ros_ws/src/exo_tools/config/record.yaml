# Defaults of the `record` node (exo_tools). Use: --ros-args --params-file $(find-pkg-share exo_tools)/params/record.yaml
recorder:
  ros__parameters:
    all: false                 # true: record every discovered topic except `exclude`
    exclude: ["/rosout", "/parameter_events"]
    output: ""                 # bag directory to create; "" -> ./bag_<date>_<time>; an existing path is an error
    discovery_period: 0.5      # s between topic discoveries (topics that appear later are picked up)
    chunk_bytes: 65536         # close an MCAP chunk at this size: a SIGKILL loses at most one open chunk
    flush_period: 0.5          # s: a non-empty chunk is closed (and handed to the OS) at least this often
    qos_depth: 1000            # subscription queue depth (reliable topics such as sim/ground_truth must not drop under load)
    status_period: 5.0         # s between progress lines (0: none)
