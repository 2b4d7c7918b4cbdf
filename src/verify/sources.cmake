set(verify_SOURCES)
