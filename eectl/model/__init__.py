"""The robot and its model: the robot file, expressions, URDF, the dynamics and their exact algebra."""
