"""Looking at a built dataset: one episode's arrays and its world (``episode``), the belief ellipses
(``ellipse``), a rerun recording (``rerun_log``) and the same content as a matplotlib figure (``figure``)."""
