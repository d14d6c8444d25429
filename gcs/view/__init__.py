"""The web view: a map of the fleet in the browser, live or over a recorded flight, and
``plan.html``, the same view in one file.  Built with Bokeh, whose JavaScript (BokehJS) ships inside
its Python package: the server serves it and a standalone page embeds it, so the page needs no
network (a basemap from a tile URL is an option).

``scene`` (the static layers), ``page`` (the Bokeh models), ``state`` (the live fleet, a flight
observer), ``server`` (the page served on 127.0.0.1), ``timeline`` and ``recorded`` (a flight
known from start to end on the time slider), ``standalone`` (``plan.html``).  Nothing here is
loaded by a command that does not show a page (Bokeh takes about a second to import).
"""
