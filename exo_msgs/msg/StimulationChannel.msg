# One stimulation channel (one muscle group of one leg). Pulse trains are biphasic; the stimulator applies the
# latest pulse width at each pulse (zero-order hold). See StimulationCommand.msg for the driver contract.
string name                 # left_quadriceps, left_hamstrings, right_quadriceps, right_hamstrings
float64 pulse_width         # [us] 0 (off) or 20..500 (RehaStim/ScienceMode range), clamped to the per-muscle PW_max
float64 current             # [mA] amplitude (hybrid FES spec: fixed at 80 mA while stimulating, 0 when off)
float64 frequency           # [Hz] pulse frequency (spec: fixed 60 Hz)
