link:
  backend: "pymav