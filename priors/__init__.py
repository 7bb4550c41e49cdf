"""Prior data files (CSV) with their sources (Markdown), installed as ``invrecon.priors``.

Read by :mod:`invrecon.data.priors`; nothing here is code.
"""
