"""Adapters (boto3), settings and observability shared by the Lambda handlers."""
