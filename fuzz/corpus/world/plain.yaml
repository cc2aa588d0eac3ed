map: tiny.yaml
