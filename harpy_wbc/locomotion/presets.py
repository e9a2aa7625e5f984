"""The tuned gait values of the locomotion scenarios, each with its reason in one line.

The measurements behind them are in the docs ("Presets" in docs/locomotion.md, and the scenario pages). A scenario
reads them when it builds a run, so a benchmark or a test may change one here for its own runs.
"""

START_TIME = 0.5  # s: the robot stands (and shifts its weight) before its first step
# the legs alone step in place quickly and narrowly: swings whose bounce on the ankle springs settles recover pushes
LEGS_ONLY_GAIT = {"swing_time": 0.21, "double_support_time": 0.03, "step_width": 0.10, "double_support_gain": 5.0,
                  "freeze_time": 0.08, "approach_height": 0.0}
YAW_RATE_GAIN = 3.0  # 1/s: after a fan failure no fan is left to turn the body, so its yaw is steered by a rate
AFTER_FAN_FAILURE = {"yaw_rate_gain": YAW_RATE_GAIN}
LEGS_WALKING_DOUBLE_SUPPORT = 0.05  # s: walking on the legs, the leaving foot's load needs this long to move off
LEGS_WALKING_SWING = 0.22  # s: walking on the legs, the swing the walking figures were measured with
LEGS_SPEED_RATE = 0.5  # m/s^2: the legs alone speed up gently (with the whole command at once the first steps fell)
LEGS_MAX_SPEED = 0.75  # m/s: the fastest the legs alone were measured to walk for 20 s
