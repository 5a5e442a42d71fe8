AWSTemplateFormatVersion: "2010-09-09"
Transform: AWS::Serverless-2016-10-31
Description: >-
  Serverless connected-vehicle speed advisory (paper §3.1), core stack: the shared
  platoon-assigner and platoon-optimizer Lambdas, the tables and the failure queues. Each
  traffic signal is a stack of its own from signal.yaml (its SPaT stream and its event source
  mapping to the assigner), so this template holds no signal ids.

Parameters:
  SpeedLimitCapMps:
    Type: Number
    Default: 0
    MinValue: 0
    MaxValue: 70
    Description: >-
      Optional cap on every MAP approach's speed limit (m/s); 0 = off, each approach keeps the
      limit its MAP carries.
  TileSizeM:
    Type: Number
    Default: 500
    MinValue: 10
    Description: Edge of the square map tiles of the trajectory table's location index (m).
  TrajectoryBucketS:
    Type: Number
    Default: 30
    MinValue: 1
    MaxValue: 3600
    Description: >-
      Time bucket of the trajectory location index (s): an assigner reads only the buckets that
      overlap the BSM age window, so vehicles that went silent are not read after a bucket or
      two. A vehicle's index entry moves (2 write units) once per bucket (docs/COST.md).
  TrajectoryIndexProjection:
    Type: String
    Default: KEYS_ONLY
    AllowedValues: [KEYS_ONLY, ALL]
    Description: >-
      What NearbyIndex stores. KEYS_ONLY: the index is written only when a vehicle's tile or
      time bucket changes (its BSMs are then read by key, one BatchGetItem per 100 vehicles);
      ALL: every BSM also rewrites the index entry (one more write unit per BSM).
  TableBillingMode:
    Type: String
    Default: PAY_PER_REQUEST
    AllowedValues: [PAY_PER_REQUEST, PROVISIONED]
    Description: >-
      Billing of the per-CV tables (trajectories and their index, advisories, signal history).
      PROVISIONED adds target-tracking auto scaling between CapacityMinUnits and
      CapacityMaxUnits; cheaper for a steady 24/7 load (docs/COST.md).
  CapacityMinUnits:
    Type: Number
    Default: 5
    MinValue: 1
    Description: >-
      PROVISIONED only: lowest read and write capacity of each auto-scaled table and index;
      set it to the expected load before a timed run (auto scaling reacts in minutes).
  CapacityMaxUnits:
    Type: Number
    Default: 4000
    MinValue: 1
    Description: PROVISIONED only, highest read and write capacity of each auto-scaled table and index.
  CapacityTargetUtilization:
    Type: Number
    Default: 80
    MinValue: 20
    MaxValue: 90
    Description: PROVISIONED only, consumed/provisioned capacity (%) auto scaling keeps.
  HistoryTtlS:
    Type: Number
    Default: 86400
    MinValue: 60
    Description: Lifetime of advisory and signal-history items (s) before DynamoDB TTL expiry.
  AAcc:
    Type: Number
    Default: 2.6
    Description: A_ACC, maximum comfortable acceleration (m/s^2, > 0).
  ABrk:
    Type: Number
    Default: -4.5
    Description: A_BRK, maximum braking deceleration (m/s^2, < 0).
  TimeGapS:
    Type: Number
    Default: 2
    Description: TIME_GAP_S, constant-time-gap T_g of the follower CTG policy (s).
  StandstillGapM:
    Type: Number
    Default: 2
    Description: STANDSTILL_GAP_M, g_stand of the CTG policy (m).
  LeaderMinOffset:
    Type: Number
    Default: 4.4704
    Description: LEADER_MIN_OFFSET, leader advisory lower bound below S_max (m/s, eq 14, 10 mph).
  DtS:
    Type: Number
    Default: 3
    Description: DT_S, MPC prediction step of the follower QP (s); advisories are re-planned every SPaT.
  MaxBsmAgeS:
    Type: Number
    Default: 2
    Description: MAX_BSM_AGE_S, BSMs older than this relative to the SPaT are ignored (s).
  AdvisoryValidityS:
    Type: Number
    Default: 3
    Description: ADVISORY_VALIDITY_S, valid_until - issued_at of every advisory (s).
  MaxPlatoonSize:
    Type: Number
    Default: 50
    MinValue: 1
    Description: MAX_PLATOON_SIZE, CVs per platoon optimizer (the paper's module capacity).
  PlatoonSplitHeadwayS:
    Type: Number
    Default: 5
    Description: PLATOON_SPLIT_HEADWAY_S, headway above which a lane queue splits (s).
  DischargeHeadwayS:
    Type: Number
    Default: 2
    Description: DISCHARGE_HEADWAY_S, saturation headway used for green-window capacity (s).
  MaxGreenWindows:
    Type: Number
    Default: 4
    MinValue: 1
    Description: MAX_GREEN_WINDOWS, how many future green windows a platoon may be planned into.
  GreenReleaseS:
    Type: Number
    Default: 1.5
    MinValue: 0
    Description: GREEN_RELEASE_S, a case II leader whose green starts within this time is advised S_max (s).
  FreeVehicles:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: FREE_VEHICLES, vehicles that pass anyway get no restriction (status free); false is the paper's rule.
  FreeSlackS:
    Type: Number
    Default: 1
    MinValue: 0
    Description: FREE_SLACK_S, a vehicle whose plan delays it by at most this is left free (s).
  ObservedSpeedArrivals:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: OBSERVED_SPEED_ARRIVALS, a vehicle above S_max is expected to keep its own speed.
  ObservedHeadways:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: OBSERVED_HEADWAYS, moving vehicles keep their present headway at the stop line.
  YellowStopDecel:
    Type: Number
    Default: 4.5
    MinValue: 0
    Description: YELLOW_STOP_DECEL, a vehicle that cannot stop at this rate drives on in the yellow (m/s2; 0 = green only).
  RedKeepsStoppingDistance:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: RED_KEEPS_STOPPING_DISTANCE, a vehicle planned into a future green crosses S/(2 YELLOW_STOP_DECEL) after its onset, at speed (false = at the onset).
  MinTimeGapS:
    Type: Number
    Default: 1
    Description: MIN_TIME_GAP_S, a follower keeping a time gap in [this, T_g] is not told to open it (s).
  LaunchAccel:
    Type: Number
    Default: 1.5
    MinValue: 0
    Description: LAUNCH_ACCEL, arrival at speed - cruise slower, accelerate at this rate to the stop line (m/s2; 0 = eq 14).
  LeadAtLimit:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: LEAD_AT_LIMIT, a free vehicle below the limit holding another close behind is advised the limit.
  FollowerFloor:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: FOLLOWER_FLOOR, case II followers' arrival caps keep the eq 14 floor (no crawling).
  FreeAtLimit:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: FREE_AT_LIMIT, every free vehicle below the limit is advised the limit, not only one holding another.
  FreeBeyondNextGreen:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: FREE_BEYOND_NEXT_GREEN, a vehicle that cannot make the next green (the queue ahead does not clear) is left free.
  HoldOnlyUnsaturated:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: HOLD_ONLY_UNSATURATED, no vehicle is held at its launch point on a lane whose queue does not clear in the next green.
  AdviseUnsaturatedOnly:
    Type: String
    Default: "true"
    AllowedValues: ["true", "false"]
    Description: ADVISE_UNSATURATED_ONLY, while any lane of an intersection is saturated (a vehicle planned beyond the next green) its vehicles are all left free.
  SaturationHoldCycles:
    Type: Number
    Default: 1
    MinValue: 0
    MaxValue: 100
    Description: SATURATION_HOLD_CYCLES, an intersection found saturated counts as saturated for this many of its cycles after (0 = only the ticks that find it).
  EntryBufferM:
    Type: Number
    Default: 120
    MinValue: 0
    MaxValue: 10000
    Description: ENTRY_BUFFER_M, vehicles this close to their MAP lane's upstream end (just through a junction) are not restricted (m; 0 = off).
  OptimizerReservedConcurrency:
    Type: Number
    Default: 0
    MinValue: 0
    Description: Reserved concurrency of the platoon optimizer; 0 leaves it unreserved.
  LogLevel:
    Type: String
    Default: INFO
    AllowedValues: [DEBUG, INFO, WARNING, ERROR]
  LogRetentionDays:
    Type: Number
    Default: 365
    AllowedValues: [1, 3, 5, 7, 14, 30, 60, 90, 120, 150, 180, 365, 400, 545, 731, 1096, 1827, 2192, 2557, 2922, 3288, 3653]
    Description: Retention of the functions' log groups (days).
  SpatMaxLeadS:
    Type: Number
    Default: 0.5
    MinValue: 0
    Description: >-
      A SPaT whose timestamp is more than this ahead of its record's Kinesis arrival time
      (server clock) is rejected (s): producer clock skew allowance (docs/SECURITY.md).
  SpatMaxLagS:
    Type: Number
    Default: 2
    MinValue: 0
    Description: >-
      A SPaT whose timestamp is more than this behind its record's Kinesis arrival time is
      rejected (s): transmission delay allowance (docs/SECURITY.md).
  VehicleLoginProvider:
    Type: String
    Default: cvadvisory.vehicles
    AllowedPattern: "^[A-Za-z0-9_.-]{1,100}$"
    Description: >-
      Developer provider name of the vehicle identity pool: the enrollment backend names its
      vehicle logins under it (docs/SECURITY.md).
  EnrollmentTrustedPrincipal:
    Type: String
    Default: ""
    Description: >-
      ARN of the principal (the OEM or fleet enrollment backend) that may assume the
      EnrollmentRole; empty = this account, whose IAM policies then decide who may.

Conditions:
  HasOptimizerReservedConcurrency: !Not [!Equals [!Ref OptimizerReservedConcurrency, "0"]]
  IsProvisioned: !Equals [!Ref TableBillingMode, PROVISIONED]
  HasEnrollmentTrustedPrincipal: !Not [!Equals [!Ref EnrollmentTrustedPrincipal, ""]]

Globals:
  Function:
    Runtime: python3.12
    Architectures: [x86_64]
    Timeout: 10
    MemorySize: 1024
    Layers: [!Ref AdvisoryLayer]
    # X-Ray: Powertools Tracer segments per invocation and SPaT record, annotated with the
    # signal tick (docs/SAM.md, Observability). The execution roles grant the X-Ray writes.
    Tracing: Active
    Environment:
      Variables:
        # Empty = the service's own endpoint (botocore ignores an empty value). Declared so
        # that `sam local invoke --env-vars` may point a function at a local cloud: SAM only
        # overrides variables the template declares (docs/SAM.md, Local invokes).
        AWS_ENDPOINT_URL_DYNAMODB: ""
        TRAJECTORY_TABLE: !Ref TrajectoryTable
        ADVISORY_TABLE: !Ref AdvisoryTable
        HISTORY_TABLE: !Ref SignalHistoryTable
        INTERSECTION_TABLE: !Ref IntersectionTable
        TILE_SIZE_M: !Ref TileSizeM
        TRAJECTORY_BUCKET_S: !Ref TrajectoryBucketS
        HISTORY_TTL_S: !Ref HistoryTtlS
        SPEED_LIMIT_CAP_MPS: !Ref SpeedLimitCapMps
        A_ACC: !Ref AAcc
        A_BRK: !Ref ABrk
        TIME_GAP_S: !Ref TimeGapS
        STANDSTILL_GAP_M: !Ref StandstillGapM
        LEADER_MIN_OFFSET: !Ref LeaderMinOffset
        DT_S: !Ref DtS
        MAX_BSM_AGE_S: !Ref MaxBsmAgeS
        ADVISORY_VALIDITY_S: !Ref AdvisoryValidityS
        MAX_PLATOON_SIZE: !Ref MaxPlatoonSize
        PLATOON_SPLIT_HEADWAY_S: !Ref PlatoonSplitHeadwayS
        DISCHARGE_HEADWAY_S: !Ref DischargeHeadwayS
        MAX_GREEN_WINDOWS: !Ref MaxGreenWindows
        GREEN_RELEASE_S: !Ref GreenReleaseS
        FREE_VEHICLES: !Ref FreeVehicles
        FREE_SLACK_S: !Ref FreeSlackS
        OBSERVED_SPEED_ARRIVALS: !Ref ObservedSpeedArrivals
        OBSERVED_HEADWAYS: !Ref ObservedHeadways
        YELLOW_STOP_DECEL: !Ref YellowStopDecel
        RED_KEEPS_STOPPING_DISTANCE: !Ref RedKeepsStoppingDistance
        MIN_TIME_GAP_S: !Ref MinTimeGapS
        LAUNCH_ACCEL: !Ref LaunchAccel
        LEAD_AT_LIMIT: !Ref LeadAtLimit
        FOLLOWER_FLOOR: !Ref FollowerFloor
        FREE_AT_LIMIT: !Ref FreeAtLimit
        FREE_BEYOND_NEXT_GREEN: !Ref FreeBeyondNextGreen
        HOLD_ONLY_UNSATURATED: !Ref HoldOnlyUnsaturated
        ENTRY_BUFFER_M: !Ref EntryBufferM
        ADVISE_UNSATURATED_ONLY: !Ref AdviseUnsaturatedOnly
        SATURATION_HOLD_CYCLES: !Ref SaturationHoldCycles
        POWERTOOLS_METRICS_NAMESPACE: CVAdvisory
        POWERTOOLS_LOG_LEVEL: !Ref LogLevel

Resources:
  AdvisoryLayer:
    Type: AWS::Serverless::LayerVersion
    Properties:
      Description: Advisory core (messages, map matching, platoons, leader, follower QP) + adapters.
      ContentUri: layers/advisory/
      CompatibleRuntimes: [python3.12]
      CompatibleArchitectures: [x86_64]
      RetentionPolicy: Delete
    Metadata:
      BuildMethod: python3.12
      BuildArchitecture: x86_64

  # One shared assigner for every signal. Signal stacks (signal.yaml) add their stream and an
  # event source mapping to it; the signal is the record's stream (eventSourceARN minus
  # SpatStreamPrefix), its MAP comes from the intersection table.
  PlatoonAssigner:
    Type: AWS::Serverless::Function
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_116
            comment: >-
              Stream-invoked: a DLQ never receives stream events; failed batches go to the
              SpatFailureQueue, the on-failure destination of each signal's event source mapping.
          - id: CKV_AWS_117
            comment: >-
              Reaches only regional AWS APIs (DynamoDB, Lambda, SQS; Kinesis through the
              mapping); a VPC would add NAT or interface endpoints and cold-start time, no control.
          - id: CKV_AWS_173
            comment: Environment holds table names and tunables, no secret; Lambda encrypts it at rest.
          - id: CKV_AWS_115
            comment: >-
              Concurrency is bounded by the mappings (one invocation per signal shard); a
              reserved limit would cap the number of signals instead.
    Properties:
      Description: Kinesis batch of SPaT -> platoons, leader advisories, one optimizer per platoon.
      CodeUri: functions/platoon_assigner/
      Handler: app.lambda_handler
      Role: !GetAtt PlatoonAssignerRole.Arn
      LoggingConfig:
        LogGroup: !Ref PlatoonAssignerLogGroup
      Environment:
        Variables:
          OPTIMIZER_FUNCTION: !Ref PlatoonOptimizer
          SPAT_STREAM_PREFIX: !Sub "${AWS::StackName}-spat-"
          SPAT_MAX_LEAD_S: !Ref SpatMaxLeadS
          SPAT_MAX_LAG_S: !Ref SpatMaxLagS
          POWERTOOLS_SERVICE_NAME: platoon-assigner
          AWS_ENDPOINT_URL_LAMBDA: ""  # see Globals: overridable by sam local invoke

  PlatoonAssignerLogGroup:
    Type: AWS::Logs::LogGroup
    DeletionPolicy: Delete
    UpdateReplacePolicy: Delete
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_158
            comment: >-
              CloudWatch Logs encrypts every log group at rest; who reads the logs is decided by
              IAM (logs:GetLogEvents), which a customer managed key would not change.
    Properties:
      LogGroupName: !Sub "/cvadvisory/${AWS::StackName}/platoon-assigner"
      RetentionInDays: !Ref LogRetentionDays

  # Execution roles: exactly the calls each handler makes, on the resources it makes them on
  # (docs/SECURITY.md, "Least privilege"). No managed policy, no Scan, no UpdateItem.
  PlatoonAssignerRole:
    Type: AWS::IAM::Role
    Properties:
      AssumeRolePolicyDocument:
        Version: "2012-10-17"
        Statement:
          - Effect: Allow
            Principal:
              Service: lambda.amazonaws.com
            Action: sts:AssumeRole
      Policies:
        - PolicyName: platoon-assigner
          PolicyDocument:
            Version: "2012-10-17"
            Statement:
              - Sid: OwnLogGroup
                Effect: Allow
                Action: [logs:CreateLogStream, logs:PutLogEvents]
                Resource: !GetAtt PlatoonAssignerLogGroup.Arn
              # Tracing: Active. SAM adds these only to roles it generates; X-Ray has no
              # resource-level permissions for them (Service Authorization Reference).
              - Sid: Traces
                Effect: Allow
                Action: [xray:PutTraceSegments, xray:PutTelemetryRecords]
                Resource: "*"
              # What a Kinesis event source mapping needs (Lambda developer guide), on this
              # stack's signal streams only: signal stacks create them later, hence the pattern.
              - Sid: ReadSignalStreams
                Effect: Allow
                Action:
                  - kinesis:DescribeStream
                  - kinesis:DescribeStreamSummary
                  - kinesis:GetRecords
                  - kinesis:GetShardIterator
                  - kinesis:ListShards
                Resource: !Sub "arn:${AWS::Partition}:kinesis:${AWS::Region}:${AWS::AccountId}:stream/${AWS::StackName}-spat-*"
              # Mappings on an enhanced fan-out consumer (signal.yaml EnhancedFanOut=true) read
              # through it (Lambda developer guide, Kinesis execution role permissions).
              - Sid: ReadSignalStreamConsumers
                Effect: Allow
                Action: [kinesis:DescribeStreamConsumer, kinesis:SubscribeToShard]
                Resource: !Sub "arn:${AWS::Partition}:kinesis:${AWS::Region}:${AWS::AccountId}:stream/${AWS::StackName}-spat-*/consumer/*"
              - Sid: FailedBatches
                Effect: Allow
                Action: sqs:SendMessage
                Resource: !GetAtt SpatFailureQueue.Arn
              - Sid: NearbyVehicles
                Effect: Allow
                Action: dynamodb:Query
                Resource: !Sub "${TrajectoryTable.Arn}/index/NearbyIndex"
              # The KEYS_ONLY index gives vehicle ids; their items are read by key.
              - Sid: NearbyVehicleItems
                Effect: Allow
                Action: dynamodb:BatchGetItem
                Resource: !GetAtt TrajectoryTable.Arn
              - Sid: Maps
                Effect: Allow
                Action: dynamodb:GetItem
                Resource: !GetAtt IntersectionTable.Arn
              - Sid: LeaderAdvisories
                Effect: Allow
                Action: dynamodb:BatchWriteItem
                Resource: !GetAtt AdvisoryTable.Arn
              - Sid: TickRows
                Effect: Allow
                Action: [dynamodb:BatchGetItem, dynamodb:PutItem]
                Resource: !GetAtt SignalHistoryTable.Arn
              - Sid: Optimizers
                Effect: Allow
                Action: lambda:InvokeFunction
                Resource: !GetAtt PlatoonOptimizer.Arn

  PlatoonOptimizer:
    Type: AWS::Serverless::Function
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_116
            comment: >-
              Async failures go to the OptimizerFailureQueue through EventInvokeConfig's
              on-failure destination (Lambda's recommended successor of a DLQ; it keeps the error).
          - id: CKV_AWS_117
            comment: Reaches only regional AWS APIs (DynamoDB, SQS); a VPC adds cost and no control.
          - id: CKV_AWS_173
            comment: Environment holds table names and tunables, no secret; Lambda encrypts it at rest.
    Properties:
      Description: One platoon's follower MPC QP (cvxopt) -> follower advisories.
      CodeUri: functions/platoon_optimizer/
      Handler: app.lambda_handler
      Role: !GetAtt PlatoonOptimizerRole.Arn
      LoggingConfig:
        LogGroup: !Ref PlatoonOptimizerLogGroup
      ReservedConcurrentExecutions: !If
        - HasOptimizerReservedConcurrency
        - !Ref OptimizerReservedConcurrency
        - !Ref AWS::NoValue
      Environment:
        Variables:
          POWERTOOLS_SERVICE_NAME: platoon-optimizer
      EventInvokeConfig:
        MaximumRetryAttempts: 1
        MaximumEventAgeInSeconds: 60
        DestinationConfig:
          OnFailure:
            Type: SQS
            Destination: !GetAtt OptimizerFailureQueue.Arn

  PlatoonOptimizerLogGroup:
    Type: AWS::Logs::LogGroup
    DeletionPolicy: Delete
    UpdateReplacePolicy: Delete
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_158
            comment: >-
              CloudWatch Logs encrypts every log group at rest; who reads the logs is decided by
              IAM (logs:GetLogEvents), which a customer managed key would not change.
    Properties:
      LogGroupName: !Sub "/cvadvisory/${AWS::StackName}/platoon-optimizer"
      RetentionInDays: !Ref LogRetentionDays

  PlatoonOptimizerRole:
    Type: AWS::IAM::Role
    Properties:
      AssumeRolePolicyDocument:
        Version: "2012-10-17"
        Statement:
          - Effect: Allow
            Principal:
              Service: lambda.amazonaws.com
            Action: sts:AssumeRole
      Policies:
        - PolicyName: platoon-optimizer
          PolicyDocument:
            Version: "2012-10-17"
            Statement:
              - Sid: OwnLogGroup
                Effect: Allow
                Action: [logs:CreateLogStream, logs:PutLogEvents]
                Resource: !GetAtt PlatoonOptimizerLogGroup.Arn
              # Tracing: Active. SAM adds these only to roles it generates; X-Ray has no
              # resource-level permissions for them (Service Authorization Reference).
              - Sid: Traces
                Effect: Allow
                Action: [xray:PutTraceSegments, xray:PutTelemetryRecords]
                Resource: "*"
              - Sid: FailedInvokes
                Effect: Allow
                Action: sqs:SendMessage
                Resource: !GetAtt OptimizerFailureQueue.Arn
              # One BatchWriteItem carries the follower advisories and the completion row.
              - Sid: FollowerAdvisoriesAndCompletion
                Effect: Allow
                Action: dynamodb:BatchWriteItem
                Resource:
                  - !GetAtt AdvisoryTable.Arn
                  - !GetAtt SignalHistoryTable.Arn

  # --- vehicles (docs/SECURITY.md, "Vehicle identity") ---------------------------------------
  # Each CV is a developer-authenticated identity of this pool: the enrollment backend (OEM or
  # fleet) vouches for it with GetOpenIdTokenForDeveloperIdentity, the vehicle exchanges the
  # token for VehicleRole credentials (AssumeRoleWithWebIdentity), and its identity id is its
  # vehicle_id in BSMs and advisories.
  VehicleIdentityPool:
    Type: AWS::Cognito::IdentityPool
    Properties:
      IdentityPoolName: !Sub "${AWS::StackName}-vehicles"
      AllowUnauthenticatedIdentities: false
      # The basic flow: the vehicle names VehicleRole, the only role that trusts this pool.
      AllowClassicFlow: true
      DeveloperProviderName: !Ref VehicleLoginProvider

  VehicleIdentityPoolRoles:
    Type: AWS::Cognito::IdentityPoolRoleAttachment
    Properties:
      IdentityPoolId: !Ref VehicleIdentityPool
      Roles:
        authenticated: !GetAtt VehicleRole.Arn

  VehicleRole:
    Type: AWS::IAM::Role
    Properties:
      MaxSessionDuration: 3600
      AssumeRolePolicyDocument:
        Version: "2012-10-17"
        Statement:
          - Effect: Allow
            Principal:
              Federated: cognito-identity.amazonaws.com
            Action: sts:AssumeRoleWithWebIdentity
            Condition:
              StringEquals:
                cognito-identity.amazonaws.com:aud: !Ref VehicleIdentityPool
              ForAnyValue:StringLike:
                cognito-identity.amazonaws.com:amr: authenticated
      Policies:
        - PolicyName: own-items
          PolicyDocument:
            Version: "2012-10-17"
            Statement:
              # Its own trajectory item only (partition key = its identity id), with the
              # attributes of a BSM item and nothing returned.
              - Sid: OwnTrajectoryItem
                Effect: Allow
                Action: [dynamodb:PutItem, dynamodb:DeleteItem]
                Resource: !GetAtt TrajectoryTable.Arn
                Condition:
                  ForAllValues:StringEquals:
                    dynamodb:LeadingKeys: ["${cognito-identity.amazonaws.com:sub}"]
                    dynamodb:Attributes: [vehicle_id, tb, ts, bsm]
                  StringEqualsIfExists:
                    dynamodb:ReturnValues: NONE
              # Its own advisories only (partition key = its identity id).
              - Sid: OwnAdvisories
                Effect: Allow
                Action: [dynamodb:Query, dynamodb:GetItem]
                Resource: !GetAtt AdvisoryTable.Arn
                Condition:
                  ForAllValues:StringEquals:
                    dynamodb:LeadingKeys: ["${cognito-identity.amazonaws.com:sub}"]

  # The enrollment backend's principal: it may vouch for vehicles of this pool, nothing else.
  EnrollmentRole:
    Type: AWS::IAM::Role
    Properties:
      AssumeRolePolicyDocument:
        Version: "2012-10-17"
        Statement:
          - Effect: Allow
            Principal:
              AWS: !If
                - HasEnrollmentTrustedPrincipal
                - !Ref EnrollmentTrustedPrincipal
                - !Sub "arn:${AWS::Partition}:iam::${AWS::AccountId}:root"
            Action: sts:AssumeRole
      Policies:
        - PolicyName: enroll-vehicles
          PolicyDocument:
            Version: "2012-10-17"
            Statement:
              - Sid: VouchForVehicles
                Effect: Allow
                Action: cognito-identity:GetOpenIdTokenForDeveloperIdentity
                Resource: !Sub "arn:${AWS::Partition}:cognito-identity:${AWS::Region}:${AWS::AccountId}:identitypool/${VehicleIdentityPool}"

  # CV trajectories: one item per vehicle (HASH vehicle_id), overwritten by every BSM and
  # deleted at trip end, so a vehicle can be limited to its own item (dynamodb:LeadingKeys).
  # NearbyIndex files each item under tb = "<tile>#<floor(ts / TrajectoryBucketS)>": an
  # assigner Queries its MAP tiles for the buckets of the BSM age window only, so vehicles
  # that passed or went silent are never read. No TTL: storage is one item per vehicle.
  TrajectoryTable:
    Type: AWS::DynamoDB::Table
    DeletionPolicy: Delete
    UpdateReplacePolicy: Delete
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_28
            comment: >-
              Transient: one item per vehicle, overwritten every second and deleted at trip end; a restore would bring back positions that are stale by then.
          - id: CKV_AWS_119
            comment: >-
              Encrypted at rest with the AWS owned key. A customer managed key would need a KMS
              grant for every vehicle principal and a KMS call path per table key refresh, and
              protects nothing IAM on the table does not (docs/SECURITY.md).
    Properties:
      BillingMode: !Ref TableBillingMode
      ProvisionedThroughput: !If
        - IsProvisioned
        - ReadCapacityUnits: !Ref CapacityMinUnits
          WriteCapacityUnits: !Ref CapacityMinUnits
        - !Ref AWS::NoValue
      AttributeDefinitions:
        - AttributeName: vehicle_id
          AttributeType: S
        - AttributeName: tb
          AttributeType: S
      KeySchema:
        - AttributeName: vehicle_id
          KeyType: HASH
      GlobalSecondaryIndexes:
        - IndexName: NearbyIndex
          KeySchema:
            - AttributeName: tb
              KeyType: HASH
            - AttributeName: vehicle_id
              KeyType: RANGE
          Projection:
            ProjectionType: !Ref TrajectoryIndexProjection
          ProvisionedThroughput: !If
            - IsProvisioned
            - ReadCapacityUnits: !Ref CapacityMinUnits
              WriteCapacityUnits: !Ref CapacityMinUnits
            - !Ref AWS::NoValue
      SSESpecification:
        SSEEnabled: true

  # Advisories are append-only: partition = vehicle, sort = tick (ms of the SPaT), so an older
  # tick can never replace a newer advisory; readers take the newest tick (Query descending,
  # Limit 1, or BatchGetItem of the last few ticks). TTL (HistoryTtlS) removes old ticks.
  AdvisoryTable:
    Type: AWS::DynamoDB::Table
    DeletionPolicy: Delete
    UpdateReplacePolicy: Delete
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_28
            comment: >-
              Transient: advisories are valid for seconds and expire by TTL (HistoryTtlS); a restore would bring back expired advice.
          - id: CKV_AWS_119
            comment: >-
              Encrypted at rest with the AWS owned key. A customer managed key would need a KMS
              grant for every vehicle principal and a KMS call path per table key refresh, and
              protects nothing IAM on the table does not (docs/SECURITY.md).
    Properties:
      BillingMode: !Ref TableBillingMode
      ProvisionedThroughput: !If
        - IsProvisioned
        - ReadCapacityUnits: !Ref CapacityMinUnits
          WriteCapacityUnits: !Ref CapacityMinUnits
        - !Ref AWS::NoValue
      AttributeDefinitions:
        - AttributeName: vehicle_id
          AttributeType: S
        - AttributeName: tick
          AttributeType: N
      KeySchema:
        - AttributeName: vehicle_id
          KeyType: HASH
        - AttributeName: tick
          KeyType: RANGE
      SSESpecification:
        SSEEnabled: true
      TimeToLiveSpecification:
        AttributeName: ttl
        Enabled: true

  # Per signal tick: the assigner's row (sk = 15-digit tick) and one completion row per
  # optimizer (sk = tick#platoon), each written by its owner alone; one Query (sk BETWEEN)
  # reads a tick's progress.
  SignalHistoryTable:
    Type: AWS::DynamoDB::Table
    DeletionPolicy: Delete
    UpdateReplacePolicy: Delete
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_28
            comment: >-
              Transient: per-tick progress rows that expire by TTL (HistoryTtlS), read within seconds.
          - id: CKV_AWS_119
            comment: >-
              Encrypted at rest with the AWS owned key. A customer managed key would need a KMS
              grant for every vehicle principal and a KMS call path per table key refresh, and
              protects nothing IAM on the table does not (docs/SECURITY.md).
    Properties:
      BillingMode: !Ref TableBillingMode
      ProvisionedThroughput: !If
        - IsProvisioned
        - ReadCapacityUnits: !Ref CapacityMinUnits
          WriteCapacityUnits: !Ref CapacityMinUnits
        - !Ref AWS::NoValue
      AttributeDefinitions:
        - AttributeName: signal_id
          AttributeType: S
        - AttributeName: sk
          AttributeType: S
      KeySchema:
        - AttributeName: signal_id
          KeyType: HASH
        - AttributeName: sk
          KeyType: RANGE
      SSESpecification:
        SSEEnabled: true
      TimeToLiveSpecification:
        AttributeName: ttl
        Enabled: true

  # MAP + timing plan per signal: configuration (surveyed, not regenerated), so no TTL, backups
  # and kept when the stack goes.
  IntersectionTable:
    Type: AWS::DynamoDB::Table
    DeletionPolicy: Retain
    UpdateReplacePolicy: Retain
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_119
            comment: >-
              Encrypted at rest with the AWS owned key; the MAPs are public geometry and signal
              plans, read by the assigner only (docs/SECURITY.md).
    Properties:
      PointInTimeRecoverySpecification:
        PointInTimeRecoveryEnabled: true
      BillingMode: PAY_PER_REQUEST
      AttributeDefinitions:
        - AttributeName: signal_id
          AttributeType: S
      KeySchema:
        - AttributeName: signal_id
          KeyType: HASH
      SSESpecification:
        SSEEnabled: true

  # PROVISIONED billing: target-tracking auto scaling of each per-CV table and index dimension
  # (Application Auto Scaling with its DynamoDB service-linked role). Cost model: docs/COST.md.
  TrajectoryWriteScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${TrajectoryTable}"
      ScalableDimension: dynamodb:table:WriteCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  TrajectoryWriteScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-TrajectoryWrite"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref TrajectoryWriteScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBWriteCapacityUtilization

  TrajectoryReadScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${TrajectoryTable}"
      ScalableDimension: dynamodb:table:ReadCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  TrajectoryReadScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-TrajectoryRead"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref TrajectoryReadScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBReadCapacityUtilization

  NearbyIndexWriteScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${TrajectoryTable}/index/NearbyIndex"
      ScalableDimension: dynamodb:index:WriteCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  NearbyIndexWriteScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-NearbyIndexWrite"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref NearbyIndexWriteScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBWriteCapacityUtilization

  NearbyIndexReadScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${TrajectoryTable}/index/NearbyIndex"
      ScalableDimension: dynamodb:index:ReadCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  NearbyIndexReadScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-NearbyIndexRead"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref NearbyIndexReadScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBReadCapacityUtilization

  AdvisoryWriteScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${AdvisoryTable}"
      ScalableDimension: dynamodb:table:WriteCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  AdvisoryWriteScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-AdvisoryWrite"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref AdvisoryWriteScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBWriteCapacityUtilization

  AdvisoryReadScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${AdvisoryTable}"
      ScalableDimension: dynamodb:table:ReadCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  AdvisoryReadScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-AdvisoryRead"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref AdvisoryReadScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBReadCapacityUtilization

  HistoryWriteScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${SignalHistoryTable}"
      ScalableDimension: dynamodb:table:WriteCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  HistoryWriteScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-HistoryWrite"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref HistoryWriteScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBWriteCapacityUtilization

  HistoryReadScaling:
    Type: AWS::ApplicationAutoScaling::ScalableTarget
    Condition: IsProvisioned
    Properties:
      ServiceNamespace: dynamodb
      ResourceId: !Sub "table/${SignalHistoryTable}"
      ScalableDimension: dynamodb:table:ReadCapacityUnits
      MinCapacity: !Ref CapacityMinUnits
      MaxCapacity: !Ref CapacityMaxUnits

  HistoryReadScalingPolicy:
    Type: AWS::ApplicationAutoScaling::ScalingPolicy
    Condition: IsProvisioned
    Properties:
      PolicyName: !Sub "${AWS::StackName}-HistoryRead"
      PolicyType: TargetTrackingScaling
      ScalingTargetId: !Ref HistoryReadScaling
      TargetTrackingScalingPolicyConfiguration:
        TargetValue: !Ref CapacityTargetUtilization
        PredefinedMetricSpecification:
          PredefinedMetricType: DynamoDBReadCapacityUtilization

  SpatFailureQueue:
    Type: AWS::SQS::Queue
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_27
            comment: >-
              False positive: SqsManagedSseEnabled encrypts every message at rest (SSE-SQS);
              the check only accepts a KmsMasterKeyId.
    Properties:
      MessageRetentionPeriod: 1209600
      SqsManagedSseEnabled: true

  OptimizerFailureQueue:
    Type: AWS::SQS::Queue
    Metadata:
      checkov:
        skip:
          - id: CKV_AWS_27
            comment: >-
              False positive: SqsManagedSseEnabled encrypts every message at rest (SSE-SQS);
              the check only accepts a KmsMasterKeyId.
    Properties:
      MessageRetentionPeriod: 1209600
      SqsManagedSseEnabled: true

# The contract the driver and the signal stacks read (docs/ARCHITECTURE.md). Exports are
# what signal.yaml imports.
Outputs:
  TrajectoryTableName:
    Value: !Ref TrajectoryTable
  AdvisoryTableName:
    Value: !Ref AdvisoryTable
  SignalHistoryTableName:
    Value: !Ref SignalHistoryTable
  IntersectionTableName:
    Value: !Ref IntersectionTable
  PlatoonAssignerName:
    Value: !Ref PlatoonAssigner
  PlatoonAssignerArn:
    Value: !GetAtt PlatoonAssigner.Arn
    Export:
      Name: !Sub "${AWS::StackName}-PlatoonAssignerArn"
  PlatoonOptimizerName:
    Value: !Ref PlatoonOptimizer
  SpatFailureQueueUrl:
    Value: !Ref SpatFailureQueue
  SpatFailureQueueArn:
    Value: !GetAtt SpatFailureQueue.Arn
    Export:
      Name: !Sub "${AWS::StackName}-SpatFailureQueueArn"
  OptimizerFailureQueueUrl:
    Value: !Ref OptimizerFailureQueue
  TileSizeM:
    Value: !Ref TileSizeM
  TrajectoryBucketS:
    Value: !Ref TrajectoryBucketS
  VehicleIdentityPoolId:
    Description: The Cognito identity pool whose developer-authenticated identities are the CVs.
    Value: !Ref VehicleIdentityPool
  VehicleLoginProvider:
    Description: Developer provider name the enrollment backend names vehicle logins under.
    Value: !Ref VehicleLoginProvider
  VehicleRoleArn:
    Description: Role a CV assumes with its identity token (AssumeRoleWithWebIdentity).
    Value: !GetAtt VehicleRole.Arn
  EnrollmentRoleArn:
    Description: Role of the enrollment backend (GetOpenIdTokenForDeveloperIdentity only).
    Value: !GetAtt EnrollmentRole.Arn
  SpatStreamPrefix:
    Description: A signal's SPaT stream is this prefix + its encoded id (advisory_cloud/naming.py).
    Value: !Sub "${AWS::StackName}-spat-"
    Export:
      Name: !Sub "${AWS::StackName}-SpatStreamPrefix"
