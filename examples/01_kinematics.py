"""Inverse and forward kinematics of the paper's robot (Table 1) on the star's waypoints.

Run: python examples/01_kinematics.py
"""
import numpy as np

from components.cartesian import star_waypoints
from components.kinematics import condition_number, forward_kinematics, inverse_kinematics
from components.parameters import RobotParameters


def main():
    robot = RobotParameters()
    points = star_waypoints()                      # (11, 3), m
    theta = inverse_kinematics(robot, points)      # (11, 3), rad
    back = forward_kinematics(robot, theta)
    for p, th in zip(points[:5], theta[:5]):
        print(f"p = {np.round(p * 1e3, 2)} mm -> theta = {np.round(np.degrees(th), 3)} deg, "
              f"cond(Jx) = {condition_number(robot, th):.2f}")
    print(f"largest IK -> FK round-trip error: {np.max(np.abs(back - points)):.2e} m")
    return float(np.max(np.abs(back - points)))


if __name__ == "__main__":
    main()
