"""`fractaliso reproduce`: every shipped paper config, and a report of paper vs fractaliso."""
