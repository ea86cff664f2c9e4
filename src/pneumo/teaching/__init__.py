"""Teaching: an animated cut-away of the cylinder and a local web page to run and watch scenarios.

``pneumo animate`` writes the animation as GIF or MP4 (:mod:`.animation`,
:mod:`.writers`); ``pneumo serve`` starts the page (:mod:`.server`), whose form
is generated from the parameter models (:mod:`.schema`) of the scenarios in
:mod:`.catalogue`.  Everything here reads a result; nothing reaches back into
the model.
"""
