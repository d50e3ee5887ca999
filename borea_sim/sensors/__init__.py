"""The sensors (paper §5): IMU, GNSS, ultrasound and magnetometer models at their own rates."""
