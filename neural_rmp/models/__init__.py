"""The networks: an image backbone, odometry and waypoint encoders, a shared regressor and one of
three heads (rmp | depth | controls), plus the LightningModule that trains them."""
