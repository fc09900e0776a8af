# Test graph for the exo_tools system tests: a heartbeat talker and the recorder (see tests/test_bag_roundtrip.py).
#   launch exo_config test_graph.launch.yaml bag:=/tmp/some_new_bag count:=100
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: count, default: "0", description: "heartbeat ticks before it exits (0: forever)"}
  - arg: {name: rate_hz, default: "50.0", description: "heartbeat rate (Hz)"}
  - node:
      pkg: exo_tools
      exec: record
      name: recorder
      param:
        - {from: "$(find-pkg-share exo_tools)/params/record.yaml"}
        - {name: output, value: "$(var bag)"}
        - {name: topics, value: ["heartbeat", "joint_states"]}
        - {name: flush_period, value: 0.2}
  - node:
      pkg: exo_tools
      exec: heartbeat
      name: heartbeat
      param:
        - {name: rate_hz, value: "$(var rate_hz)"}
        - {name: count, value: "$(var count)"}
