"""Looking at a flight while it flies (issue 16): the Foxglove WebSocket server, the terminal
status line, progress bars on long commands, and the shipped Foxglove layout."""
