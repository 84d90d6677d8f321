follower:
  v_des: fast
