"""``delta-cosim serve``: a live view of any co-simulation in the browser (Bokeh server).

The layers, one way: the run goes in its own process (:mod:`.worker`, which feeds the rows out through
:mod:`.feed` and takes Pause, Resume, Stop and gain changes through :mod:`.steering`, the master's steering
hook); the server side holds the runs (:mod:`.runs`, no Bokeh), guards every request (:mod:`.gate`: the token,
the folder) and draws the page (:mod:`.page`, :mod:`.robot_view`); :mod:`.server` puts them together and
:mod:`.command` is the command.
"""
