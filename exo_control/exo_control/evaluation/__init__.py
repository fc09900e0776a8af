"""The WECC experiment (issue 4, point 4): the paper's protocol in the simulator, scored like Tables VI and VIII.

Pure Python, no rclpy (graph trials start the installed node graph as processes and read its bag):

- :mod:`.protocol`  experiment settings (config/params/wecc_experiment.yaml) and the list of trials;
- :mod:`.trial`     one headless batch trial (ExoSim + ControlPipeline) -> :class:`.trial.TrialLog` (npz + json);
- :mod:`.scoring`   heel strikes, per-leg stance/swing, per-cycle means in Nm/kg, gait-cycle curves;
- :mod:`.claims`    claims C3-C9, C11, C13, C15 of spec/wecc.md §9.1 with pass/fail;
- :mod:`.report`    markdown/csv tables beside the paper's numbers, PNG plots;
- :mod:`.runner`    parallel batch runs (<= 2 workers) with a progress bar and resume;
- :mod:`.graph`     graph trials (launch runner + config/launch/wecc_trial.launch.yaml) and bag -> TrialLog;
- :mod:`.cli`       the ``wecc_experiment`` command.
"""
