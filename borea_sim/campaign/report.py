"""placeholder"""
def write_report(out):
    return None
