# openapi-python-client's settings for openapi.yaml (scripts/ci/clients.sh; the README's
# command). GET /openapi.yaml answers `application/yaml`, a media type the generator has no
# reader for (it knows JSON, `text/*` and octet-stream, and warns on the rest): the client
# reads that answer as text, the document as served.
content_type_overrides:
  application/yaml: text/plain
