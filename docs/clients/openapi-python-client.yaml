# Configuration for openapi-python-client (https://github.com/openapi-generators/openapi-python-client):
#   openapi-python-client generate --url http://127.0.0.1:8000/api/v1/openapi.json \
#       --config docs/clients/openapi-python-client.yaml
# The generator reads only application/octet-stream as bytes; these answers are bytes of their own types.
project_name_override: swarmevo-client
package_name_override: swarmevo_client
content_type_overrides:
  video/mp4: application/octet-stream
  image/png: application/octet-stream
