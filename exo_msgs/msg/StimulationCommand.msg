# Stimulation command for all channels of the FES stimulator (topic stim_cmd). This is the seam to a device
# driver: a ScienceMode (RehaStim-class) driver subscribes here, maps each channel name to its hardware channel,
# and sends one pulse-train update per message ("channel list mode" update with pulse width in us and current
# in mA; the frequency is the group period). The allocator guarantees: antagonists (quadriceps/hamstrings of one
# leg) are never both non-zero, pulse width is 0 or within [20, PW_max], current and frequency are the
# configured fixed values. stop=true means: stop all channels now (e-stop or safety stop); a driver must then
# send the device's stop command and ignore channel values.
std_msgs/Header header
exo_msgs/StimulationChannel[] channels
bool stop
