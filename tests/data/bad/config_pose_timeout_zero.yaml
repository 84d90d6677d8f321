link: {pose_timeout_s: 0}
