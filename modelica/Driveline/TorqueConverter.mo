within Driveline;
model TorqueConverter "Static torque converter (paper eq. 2-5): K-factor and torque ratio over speed ratio"
  constant Integer maxSpeedRatioPoints = 24 "Speed-ratio breakpoints the tables hold";
  parameter Real speedRatioTable[maxSpeedRatioPoints](each unit = "1") = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.81, 0.82, 0.83, 0.84, 0.85, 0.86, 0.87, 0.88, 0.89, 0.9, 0.92, 0.94, 0.9599999999999999, 0.9799999999999998, 0.9999999999999997} "Speed-ratio breakpoints, turbine over impeller speed";
  parameter Real kFactorTable[maxSpeedRatioPoints](each unit = "rad/(s.sqrt(N.m))") = {23.27124, 23.203492, 23.00025, 22.966376, 23.288177, 23.762408, 24.592314, 25.879515, 27.590138, 27.810317, 28.132117, 28.436981, 28.792655, 29.24995, 29.690308, 30.401656, 31.07913, 32.146152, 33.467227, 36.549735, 41.393675, 41.393675, 41.393675, 41.393675} "K-factor at the speed-ratio breakpoints";
  parameter Real torqueRatioTable[maxSpeedRatioPoints](each unit = "1") = {2.232, 2.075, 1.975, 1.846, 1.72, 1.564, 1.409, 1.254, 1.096, 1.08, 1.061, 1.043, 1.028, 1.012, 1.002, 1.002, 1.001, 0.998, 0.999, 1.001, 1.002, 1.002, 1.002, 1.002} "Torque ratio, turbine over impeller torque, at the breakpoints";
  parameter Boolean tableExtrapolate = false "Extrapolate the tables linearly instead of holding their edges";
  parameter Boolean couplingPoint = true
    "true: capacity falls linearly to zero between couplingStart and speed ratio 1, and above 1 the converter is a mirrored fluid coupling; false: the tables apply at every speed ratio, as in Simulink's sldemo_autotrans";
  parameter Real couplingStart(unit = "1", min = 0, max = 0.999) = 0.94 "Speed ratio where the capacity starts falling to zero";
  parameter Real speedEpsilon(unit = "rad/s", min = 1e-12) = 1e-3 "Speed below which a shaft counts as stopped in the speed ratio";
  input Real impellerSpeed(unit = "rad/s", start = 0) "Impeller (engine) speed";
  input Real turbineSpeed(unit = "rad/s", start = 0) "Turbine (gearbox input) speed";
  output Real impellerTorque(unit = "N.m") "Torque the impeller takes from the engine, eq. (3); negative in overrun";
  output Real turbineTorque(unit = "N.m") "Torque the turbine gives to the gearbox, eq. (2); negative in overrun";
  output Real speedRatio(unit = "1") "Turbine over impeller speed";
protected
  Real impellerSpeedForward(unit = "rad/s") = max(impellerSpeed, 0) "Impeller speed, forward only";
  Real turbineSpeedForward(unit = "rad/s") = max(turbineSpeed, 0) "Turbine speed, forward only";
  Boolean overrun = couplingPoint and turbineSpeedForward > impellerSpeedForward "Turbine drives the impeller";
  Real drivingRatio(unit = "1") "Speed ratio of the driven to the driving member, 0..1 with the coupling point";
  Real capacity(unit = "N.m.s2/rad2") "Driving torque over driving speed squared, 1/K^2";
equation
  speedRatio = turbineSpeed/max(impellerSpeed, speedEpsilon);
  drivingRatio = if not couplingPoint then speedRatio
    elseif overrun then impellerSpeedForward/max(turbineSpeedForward, speedEpsilon)
    else turbineSpeedForward/max(impellerSpeedForward, speedEpsilon);
  capacity = (if couplingPoint then
      (1/Tables.interp1(speedRatioTable, kFactorTable, min(drivingRatio, couplingStart), tableExtrapolate))^2
      *(if drivingRatio > couplingStart then (1 - drivingRatio)/(1 - couplingStart) else 1)
    else (1/Tables.interp1(speedRatioTable, kFactorTable, drivingRatio, tableExtrapolate))^2);
  impellerTorque = if overrun then -capacity*turbineSpeedForward^2
    elseif couplingPoint then capacity*impellerSpeedForward^2 else capacity*impellerSpeed^2;
  turbineTorque = if overrun then impellerTorque
    else Tables.interp1(speedRatioTable, torqueRatioTable, drivingRatio, tableExtrapolate)*impellerTorque;
end TorqueConverter;
