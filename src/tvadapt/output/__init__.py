"""What tvadapt draws and writes for people: the figures (one matplotlib guard) and the HTML report."""
