# Test graph for remapping (tests/test_remap.py): the heartbeat's topics renamed in the launch file.
launch:
  - arg: {name: beat_topic, default: "beat_from_launch", description: "where `heartbeat` is remapped to"}
  - node:
      pkg: exo_tools
      exec: heartbeat
      name: remapped_heartbeat
      namespace: "$(env EXO_TEST_NS exo_test)"
      on_exit: shutdown
      remap:
        - {from: heartbeat, to: "$(var beat_topic)"}
        - {from: joint_states, to: /remapped/joint_states}
      param:
        - {name: rate_hz, value: 20.0}
