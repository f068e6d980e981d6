"""hexsim over ROS 2: hexrun's node as a process (:mod:`hexsim.ros2.process`), a link that
feeds it sensor samples over DDS in lockstep and reads its answers
(:class:`~hexsim.ros2.link.StabiliserLink`), and a stand-in for the in-process stabiliser
that the simulated robot's controller calls (:class:`~hexsim.ros2.remote.RemoteStabiliser`),
so that a closed-loop episode runs with the stabiliser in its own process. rclpy is imported
only when a link is made (extra ``ros2``)."""
