"""The ROS wing: the topic contract, node support, the learning-side nodes, bags and the graph run."""
