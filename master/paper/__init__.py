"""``cbv paper``: the seed paper (Chen, Jin and Xuan 2021) reproduced.

:mod:`.data` holds the paper's numbers, :mod:`.runs` runs its scenarios,
:mod:`.analysis` computes numbers from the runs and :mod:`.claims` decides the
paper's qualitative claims from them; :mod:`.figures` and :mod:`.figures_contact`
draw its figures, :mod:`.table1` writes its Table I beside ours, :mod:`.findings`
computes what the report's text quotes, :mod:`.narrative` and :mod:`.tables`
build the report in the words of ``templates/`` (:mod:`.prose`), :mod:`.report`
renders it, and :mod:`.command` is the command that writes it all (file names:
:mod:`.outputs`). Beyond the paper: :mod:`.half_car` runs its pavements with a half
car, :mod:`.beyond` and :mod:`.figures_half_car` report them in a section of their own.
"""
