folower:
  v_des: 0.7
