"""What the robot knows of itself: IMU orientation filter and leg-kinematics state estimate
(Sec. 4, 6.4)."""
