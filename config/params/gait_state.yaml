# Gait-state machine (exo_estimation gait_state_node). spec/wecc.md §2, §10 items 7-9.
gait_state_node:
  ros__parameters:
    threshold_mode: ratio      # ratio: F_j / (F_l + F_r) > r_lim | absolute: F_j > f_lim
    r_lim: 0.10                # ratio threshold (spec §2 suggestion)
    f_lim: 20.0                # [N] absolute threshold per foot (threshold_mode absolute)
    flight_floor: 40.0         # [N] FLIGHT below this total vertical force (0.2 m_exo g for the exo-only sim GRF;
                               #     scale it with the body weight on the real device, e.g. 50 N + ...)
    min_dwell: 0.150           # [s] at most one state change per 150 ms (paper), a minimum dwell (§10 item 8)
    alpha_rescale: false       # §10 item 9: alpha_eff = clip((alpha - r_lim)/(1 - 2 r_lim), 0, 1); false = paper (8)
    gamma_max: 1.0             # |gamma| clip of (18) (friction cone mu ~ 1)
    sync: exact                # exact: publish once both feet have the same stamp | latest: on each arrival
    stale_timeout: 0.05        # [s] sync latest: the other foot older than this = stale; idle reporting
    diagnostics_period: 1.0    # [s]
