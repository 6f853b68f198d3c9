"""``ptsmc tune``: the predefined times and uncertainty bounds a robot's actuators can afford.

The predefined-time guarantee holds only while the torque stays unsaturated. For a params file
(what the two nodes run), :mod:`.sweep` finds the smallest Tc1 + Tc2, the file's Tc1:Tc2 split
kept, at which the commanded (unclamped) peak torque stays within the effort limits on every
joint, over the run and over sampled initial errors and model scalings, on the fused offline
loop; :mod:`.bounds` turns a joint-torque disturbance bound into the acceleration-level bounds
b0, b1, b2 of eq. (24) through the nominal model; :mod:`.cli` is the command, :mod:`.plot`
its figure.
"""
