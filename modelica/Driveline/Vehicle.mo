within Driveline;
model Vehicle
  "Gearbox, final drive, wheels and longitudinal vehicle dynamics (paper eq. 6-12)"
  constant Integer maxGears = 8 "Forward gears the gearbox holds";
  parameter Integer numberOfGears(min = 1, max = maxGears) = 5 "Forward gears in use";
  parameter Real gearRatios[maxGears](each unit = "1", each min = 1e-6) = {3.65, 2.79, 1.8, 1.28, 1.0, 1.0, 1.0, 1.0} "Gear ratios R_TR, input over output speed; entries past numberOfGears unused";
  parameter Real gearboxEfficiency(unit = "1", min = 1e-3, max = 1) = 0.9 "Gearbox efficiency eta_TR";
  parameter Real inputInertia(unit = "kg.m2", min = 0) = 0.05 "Turbine and gearbox input shaft moment of inertia";
  parameter Real finalDriveRatio(unit = "1", min = 1e-6) = 3.6 "Final drive ratio R_FDR";
  parameter Real finalDriveEfficiency(unit = "1", min = 1e-3, max = 1) = 1 "Final drive efficiency eta_FDR";
  parameter Real mass(unit = "kg", min = 1e-3) = 1100 "Vehicle mass m_v";
  parameter Real wheelRadius(unit = "m", min = 1e-3) = 0.3 "Effective wheel radius R_w";
  parameter Real wheelInertia(unit = "kg.m2", min = 0) = 2.4 "Moment of inertia of all wheels together";
  parameter Real frontalArea(unit = "m2", min = 0) = 2 "Frontal area A_f";
  parameter Real dragCoefficient(unit = "1", min = 0) = 0.3 "Aerodynamic drag coefficient c_d";
  parameter Real airDensity(unit = "kg/m3", min = 0) = 1.199 "Density of ambient air rho_a";
  parameter Real rollingCoefficient(unit = "1", min = 0) = 0.012 "Rolling resistance coefficient c_r";
  parameter Real roadLoadF0(unit = "N", min = 0) = 0 "Constant coast-down road load";
  parameter Real roadLoadF1(unit = "N.s/m") = 0 "Coast-down road load per speed";
  parameter Real roadLoadF2(unit = "N.s2/m2") = 0 "Coast-down road load per speed squared";
  parameter Real gravity(unit = "m/s2") = 9.80665 "Gravitational acceleration";
  parameter Real standstillSpeed(unit = "m/s", min = 1e-9) = 0.01 "Speed below which friction forces fade out linearly";
  parameter Real initialSpeed(unit = "m/s", min = 0) = 0 "Vehicle speed at the start";
  constant Real gearNumbers[maxGears] = {1, 2, 3, 4, 5, 6, 7, 8} "Gear numbers, breakpoints of the ratio table";
  input Integer gear(start = 1) "Engaged gear, 1..numberOfGears; values outside are clamped";
  input Real inputTorque(unit = "N.m", start = 0) "Torque into the gearbox (turbine torque)";
  input Real brakeForce(unit = "N", start = 0) "Brake force at the tyres, >= 0, opposes motion";
  input Real roadSlope(unit = "rad", start = 0) "Road inclination, positive uphill";
  output Real speed(unit = "m/s", start = initialSpeed, fixed = true) "Vehicle speed v";
  output Real distance(unit = "m", start = 0, fixed = true) "Distance travelled";
  output Real acceleration(unit = "m/s2") "Vehicle acceleration dv/dt";
  output Real inputSpeed(unit = "rad/s") "Gearbox input (turbine) speed";
  output Real outputSpeed(unit = "rad/s") "Gearbox output (propeller shaft) speed";
  output Real outputTorque(unit = "N.m") "Gearbox output torque, eq. (6)";
protected
  Real gearRatio(unit = "1") "Ratio of the engaged gear";
  Real wheelTorque(unit = "N.m") "Torque at the driven wheels, eq. (8)";
  Real resistance(unit = "N") "Rolling, constant road load and brake forces: friction that opposes motion";
  Real drivingForce(unit = "N") "Wheel force minus aerodynamic, grade and speed-dependent road loads";
  Real equivalentMass(unit = "kg", min = 0) "Vehicle mass plus the rotating inertias reflected to the wheels";
equation
  gearRatio = Tables.interp1(gearNumbers, gearRatios, min(max(gear, 1), numberOfGears), false);
  inputSpeed = speed/wheelRadius*finalDriveRatio*gearRatio;
  outputSpeed = speed/wheelRadius*finalDriveRatio;
  outputTorque = if inputTorque >= 0 then inputTorque*gearRatio*gearboxEfficiency else inputTorque*gearRatio/gearboxEfficiency;
  wheelTorque = if outputTorque >= 0 then outputTorque*finalDriveRatio*finalDriveEfficiency else outputTorque*finalDriveRatio/finalDriveEfficiency;
  resistance = rollingCoefficient*mass*gravity*cos(roadSlope) + roadLoadF0 + max(brakeForce, 0);
  drivingForce = wheelTorque/wheelRadius - 0.5*airDensity*dragCoefficient*frontalArea*speed*abs(speed)
    - mass*gravity*sin(roadSlope) - roadLoadF1*speed - roadLoadF2*speed*abs(speed);
  equivalentMass = mass + (wheelInertia + inputInertia*(gearRatio*finalDriveRatio)^2)/wheelRadius^2;
  equivalentMass*acceleration = drivingForce - resistance*min(max(speed/standstillSpeed, -1), 1);
  der(speed) = acceleration;
  der(distance) = speed;
end Vehicle;
