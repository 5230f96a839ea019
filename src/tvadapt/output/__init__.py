"""What tvadapt draws and writes for people: the figures (one matplotlib guard) and the HTML report."""

# tvadapt.output.report.report (also tvadapt.report) and the figures of tvadapt.output._figures (its __all__; they need
# matplotlib, so nothing of them is imported here)
__all__: list[str] = []
