# The XYZ200M with cross-coupling between its axes switched on (a three-axis run:
# run_loop --axes x,y,z --stage coupled). Assumed, not measured: flexure-guided XYZ stages
# are specified with an inter-axis crosstalk of the order of 1 % of the driven axis'
# displacement (out-of-plane error of the in-plane axes, and in-plane error of the vertical
# one). We take 1 % of x on z and 0.5 % of z on y, so the largest coupled error (1 % of x's
# +-30 um) is about 0.3 um: ten times the compensated tracking error, and what a user who
# tunes one axis at a time would see on the others.
/**/stage:
  ros__parameters:
    z:
      coupling_axis: "x"
      coupling_gain: 0.01       # [um per um of x]
    y:
      coupling_axis: "z"
      coupling_gain: 0.005      # [um per um of z]
