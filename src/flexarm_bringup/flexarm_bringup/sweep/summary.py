def write_summary(spec, table, out):
    pass
