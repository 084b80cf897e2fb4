"""rosbag2 reading, writing, sample runs, replay and recording, with the pure-Python rosbags library."""
