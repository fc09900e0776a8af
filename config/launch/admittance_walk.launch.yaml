# Walking simulation with the admittance-shaping controller on the hips (spec/admittance_shaping.md, issue 5).
#   launch exo_config admittance_walk.launch.yaml bag:=results/admittance/walk_bag [enabled:=true]
# - sim_node (exo_sim) in the cuffs human mode, so there is a leg coupled to the exo through compliant cuffs, as
#   in the paper's model; the admittance law is unstable without a coupled leg (spec §7, §9);
# - admittance_node on the hips only (its JointTorqueCommand names left_hip and right_hip);
# - the knees get NO command: the last hop keeps the latest command per joint and its per-joint watchdog holds a
#   joint without commands at zero torque, i.e. the knees run "zero torque" (no-drive-like, with rotor and friction).
#   To drive the knees with another controller, add a node that publishes only the knee names.
# - the recorder writes joint_states, joint_torque_cmd, sim/ground_truth (true human torque) and diagnostics.
# Gains: A_d = 0.05 synthesized for the simulated hip (config/admittance_gains_sim_hip.yaml, made by
#   admittance_synthesize --target 0.05 --model config/params/admittance_model_sim_hip.yaml
#   --output config/admittance_gains_sim_hip.yaml); copied below because exo_config installs only its
#   launch/params/urdf/eds folders. Pass gains_file:=<path> to use another design. The rate must equal the sim's.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: enabled, default: "true", description: "admittance assistance on from the start (false: baseline)"}
  - arg: {name: gains_file, default: "", description: "gains YAML written by admittance_synthesize (empty: below)"}
  - arg: {name: rate, default: "333.33", description: "control rate [Hz] of the sim and the controller"}
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: human_mode, value: cuffs}
        - {name: control_rate, value: "$(var rate)"}
  - node:
      pkg: exo_control
      exec: admittance_node
      name: admittance_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/admittance.yaml"}
        - {name: gains_file, value: "$(var gains_file)"}
        - {name: K_theta, value: 42.847}
        - {name: K_omega, value: -9.1823}
        - {name: K_alpha, value: 1.34966}
        - {name: omega_l0, value: 88.143}
        - {name: rate, value: "$(var rate)"}
        - {name: torque_limit, value: 40.0}
        - {name: enabled, value: "$(var enabled)"}
  - node:
      pkg: exo_tools
      exec: record
      name: recorder
      param:
        - {from: "$(find-pkg-share exo_tools)/params/record.yaml"}
        - {name: output, value: "$(var bag)"}
        - {name: topics, value: ["joint_states", "joint_torque_cmd", "sim/ground_truth", "diagnostics"]}
