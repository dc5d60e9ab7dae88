<?xml version="1.0" encoding="UTF-8"?>
<additional>
  <vType id="car" vClass="passenger" length="4.5" minGap="0.0" maxSpeed="55.555556" accel="2.6" decel="4.5" emergencyDecel="9.0" speedFactor="normc(1.0,0.1,0.8,1.2)" carFollowModel="Wiedemann" security="0.5" estimation="0.5" />
  <vType id="van" vClass="delivery" length="6.0" minGap="0.0" maxSpeed="55.555556" accel="2.6" decel="4.5" emergencyDecel="9.0" speedFactor="normc(1.0,0.1,0.8,1.2)" carFollowModel="Wiedemann" security="0.5" estimation="0.5" />
  <vType id="bus" vClass="bus" length="12.0" minGap="0.0" maxSpeed="27.777778" accel="1.2" decel="4.0" emergencyDecel="7.0" speedFactor="normc(1.0,0.05,0.9,1.1)" carFollowModel="Wiedemann" security="0.5" estimation="0.5" />
  <vType id="truck_unloaded" vClass="trailer" length="16.5" minGap="0.0" maxSpeed="22.222222" accel="1.0" decel="4.0" emergencyDecel="7.0" speedFactor="normc(1.0,0.05,0.9,1.1)" carFollowModel="Wiedemann" security="0.5" estimation="0.5" />
  <vType id="truck_loaded" vClass="trailer" length="16.5" minGap="0.0" maxSpeed="22.222222" accel="1.0" decel="4.0" emergencyDecel="7.0" speedFactor="normc(1.0,0.05,0.9,1.1)" carFollowModel="Wiedemann" security="0.5" estimation="0.5" />
</additional>
