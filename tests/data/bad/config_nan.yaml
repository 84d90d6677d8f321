follower:
  v_des: .nan
