# Walking simulation with the admittance-shaping controller on the hips (spec/admittance_shaping.md, issue 5).
#   launch exo_config admittance_walk.launch.yaml bag:=results/admittance/walk_on [enabled:=true] [duration:=25]
#   launch exo_config admittance_walk.launch.yaml bag:=results/admittance/walk_off enabled:=false   (baseline)
#   admittance_walk_eval bags --baseline results/admittance/walk_off --assisted results/admittance/walk_on
# (`admittance_walk_eval graph` records both and compares them.)
# - sim_node (exo_sim) in the cuffs human mode: the person's segments are coupled to the exo through compliant
#   cuffs, as in the paper's model; the admittance law is unstable without a coupled leg (spec §7, §9). Simulated
#   time in lockstep: sample k+1 is stepped once a joint_torque_cmd stamped with sample k arrived. The admittance
#   node answers every sample with its hip-only command (enabled or not: zero torque while disabled), so that
#   command alone drives the lockstep. The sim exits after `duration` simulated seconds and stops the graph.
# - admittance_node on the hips only (its JointTorqueCommand names left_hip and right_hip), on simulated time so its
#   stale-input watchdog measures simulated, not wall, time (a loaded machine would otherwise trip it).
# - gait_state_node (exo_estimation, config/params/gait_state.yaml) classifies the sim's foot forces; with
#   gating:=swing (the default here) the admittance node passes each hip's torque only in that leg's swing and ramps
#   it to zero in stance (gate_ramp_time 0.1 s), and gives zero torque on a stale or FLIGHT gait state. gating:=none
#   runs the law over the whole cycle (the ungated comparison of docs/admittance_walk.md).
# - knees: NO command, i.e. zero motor torque (no-drive knees: rotor inertia and friction remain). The last hop keeps
#   the latest command per joint and arms its per-joint watchdog at a joint's first command, so the never-commanded
#   knees stay at zero torque without a fault. Zero rather than WECC transparency on the knees: the only
#   difference between enabled:=true and the enabled:=false baseline is then the hip controller, as the comparison
#   needs (see docs/admittance_walk.md).
# - the recorder writes joint_states, joint_torque_cmd, sim/ground_truth (true human torque), safety_state and
#   diagnostics.
# Gains: A_d = 0.05 synthesized for the simulated hip (config/admittance_gains_sim_hip.yaml, made by
#   admittance_synthesize --target 0.05 --model config/params/admittance_model_sim_hip.yaml
#   --output config/admittance_gains_sim_hip.yaml); copied below because exo_config installs only its
#   launch/params/urdf/eds folders. Pass gains_file:=<absolute path> to use another design. The rate must equal the
#   sim's.
launch:
  - arg: {name: bag, description: "bag directory the recorder creates (must not exist)"}
  - arg: {name: enabled, default: "true", description: "admittance assistance on from the start (false: no-drive baseline)"}
  - arg: {name: gains_file, default: "", description: "gains YAML written by admittance_synthesize (empty: below)"}
  - arg: {name: rate, default: "333.33", description: "control rate [Hz] of the sim and the controller"}
  - arg: {name: duration, default: "25.0", description: "simulated trial time [s]; the sim then stops the graph"}
  - arg: {name: seed, default: "1", description: "simulator seed (the same seed as a batch trial)"}
  - arg: {name: torque_limit, default: "40.0", description: "per-hip clip of the admittance law [N m]"}
  - arg: {name: gating, default: "swing", description: "admittance phase gating: swing (only in each leg's swing) or none"}
  - arg: {name: gate_ramp_time, default: "0.1", description: "[s] gate ramp at toe-off / heel strike (gating swing)"}
  - arg: {name: start_delay, default: "2.0", description: "[s wall] sim holds at t = 0 so the recorder discovers it"}
  - node:
      pkg: exo_sim
      exec: sim_node
      name: sim_node
      on_exit: shutdown
      param:
        - {from: "$(find-pkg-share exo_config)/params/sim.yaml"}
        - {name: truth_subscribers, value: 1}   # start once the recorder listens: the bag has the whole trial
        - {name: joint_states_subscribers, value: 2}   # and the admittance node (plus the recorder)
        - {name: human_mode, value: cuffs}
        - {name: control_rate, value: "$(var rate)"}
        - {name: sim_time_mode, value: true}
        - {name: lockstep, value: true}
        - {name: duration, value: "$(var duration)"}
        - {name: seed, value: "$(var seed)"}
        - {name: start_delay, value: "$(var start_delay)"}
  - node:
      pkg: exo_estimation
      exec: gait_state_node
      name: gait_state_node
      param:
        - {from: "$(find-pkg-share exo_config)/params/gait_state.yaml"}
        - {name: use_sim_time, value: true}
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
        - {name: torque_limit, value: "$(var torque_limit)"}
        - {name: enabled, value: "$(var enabled)"}
        - {name: gating, value: "$(var gating)"}
        - {name: gate_ramp_time, value: "$(var gate_ramp_time)"}
        - {name: use_sim_time, value: true}
  - node:
      pkg: exo_tools
      exec: record
      name: recorder
      param:
        - {from: "$(find-pkg-share exo_tools)/params/record.yaml"}
        - {name: output, value: "$(var bag)"}
        - {name: topics, value: ["joint_states", "joint_torque_cmd", "sim/ground_truth", "safety_state",
                                 "gait_state", "diagnostics"]}
