# crdbrd::sim — simulated GRBL laser and HPGL plotter, over a pseudo-terminal or TCP.
